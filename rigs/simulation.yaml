# @package _global_
# The paper's simulation rig (Sec. 4, Table 1): assets/rig.xml as it is, two
# identical rams facing each other, an ideal spring and ideal sensors. Every
# value is the config default: node 1 rests at x = 240 mm (Eq. 11), each ram's
# stroke reads 240 mm there, so ram 1's base is at x = 0 and ram 2's at 0.60 m.
rig:
  name: simulation
  xml: rig.xml
  n_rams: 2
  first_node_x: 0.24
  node_stroke: [0.24]
