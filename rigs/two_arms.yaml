# @package _global_
# Two hydraulic arms carry one bar (assets/two_arms.xml, hydromj/arms.py): each arm a
# base, a boom, a stick and a gripper driven by three cylinders pinned between links,
# gravity on. The bar's two rigid halves are joined by a spring (3 kN/m, the paper's
# object stiffness; 0.1 m free gap), each half held in one gripper.
# Cylinders and valves (chosen for a small machine, see docs/arms.md): 10 MPa supply;
# boom 40/22 mm bore/rod, 200 mm stroke; stick 32/18 mm, 200 mm; wrist 25/14 mm,
# 120 mm; each holds the arm against gravity with a margin of 10 or more at rest.
# The valves are Table 1's servovalve with a smaller port (orifice area gradient
# 6 mm^2/mm) sized to these cylinders.
rig:
  name: two_arms
  kind: arms
  xml: two_arms.xml
  n_rams: 2
  base_distance: 2.7
  grasp_height: 0.3
  cylinders:
    boom_cylinder: {piston_area: 1.2566e-3, annulus_area: 8.765e-4, stroke: 0.20}
    stick_cylinder: {piston_area: 8.042e-4, annulus_area: 5.498e-4, stroke: 0.20}
    wrist_cylinder: {piston_area: 4.909e-4, annulus_area: 3.370e-4, stroke: 0.12}
hydraulics:
  supply_pressure: 10.0e6
  line_volume: 2.0e-5
  orifice_area_gradient: 0.006
object:
  stiffness: 3000.0
  free_length: 0.1
control:
  kp: 250.0
# The admittance comparator, tuned on this rig by scripts/tune_admittance.py (seed 1000; docs/compare.md).
admittance:
  gain: 0.0128
  time_constant_s: 0.3
