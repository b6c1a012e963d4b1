# @package _global_
# N rams on one object (the paper's stated future work): the paper's rig
# repeated along x. The object is N - 1 identical springs in series (k = 3 kN/m,
# l = 120 mm); ram i grips node i, at rest at x = 240 + 120 (i - 1) mm;
# mountings alternate (ram 1 extends towards +x, ram 2 towards -x, ...); every
# ram has Table 1's parameters and sweeps the paper's own-stroke range
# ([0.04, 0.44] m on the sine of Eqs. 11-12). N = 2 is exactly the paper's rig.
# Choose N with rig.n_rams=N.
rig:
  name: chain
  xml: rig.xml
  n_rams: 3
  first_node_x: 0.24
  node_stroke: [0.24]
# The admittance comparator, tuned on this rig by scripts/tune_admittance.py (seed 1000; docs/compare.md).
admittance:
  gain: 0.0256
  time_constant_s: 0.3
