# @package _global_
# The paper's simulation rig (Sec. 4, Table 1): assets/rig.xml, identical rams,
# an ideal spring and sensors. Every value is the config default.
rig:
  name: simulation
  xml: rig.xml
