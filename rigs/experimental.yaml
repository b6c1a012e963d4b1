# @package _global_
# Twin of the paper's experimental rig (Sec. 5.1, Fig. 9). From the paper:
# supply 7.6 MPa; two double-rod rams, 38.1 mm bore, 25.4 mm rods (equal areas
# pi/4 (38.1^2 - 25.4^2) mm^2 = 6.3335e-4 m^2 both sides), strokes 610 mm and
# 200 mm; K_p = 250 V/m; object of two spring banks, 5.3 kN/m; load cell through
# a critically damped low-pass, two real poles at -25 rad/s; learning at about
# 80 Hz; learning re-initialised whenever |F| > 100 N.
# Not in the paper (chosen, see docs/experimental.md): the valve data of the
# Moog D765 (ram 1) and Moog 31 series (ram 2), line volumes, masses, and the
# imperfections, calibrated so that the P-control benchmark of Eqs. 22-23 gives
# about 40 N peak to peak with a slow drift of the mean (Fig. 10).
# Mounting (chosen): node 1 rests at x = 485 mm, node 2 at 705 mm (Eqs. 22-23);
# ram 1's stroke reads 485 mm there (base at x = 0), ram 2's 100 mm, the middle
# of its 200 mm stroke (base at x = 0.805 m).
rig:
  name: experimental
  xml: rig.xml
  n_rams: 2
  first_node_x: 0.485
  node_stroke: [0.485, 0.10]
  cylinders:
    ram1_cylinder: {stroke: 0.61, spool_gain: 4.06e-5, spool_natural_frequency: 942.478, spool_damping_ratio: 0.5}
    ram2_cylinder: {stroke: 0.20, spool_gain: 2.64e-5, spool_natural_frequency: 502.655, spool_damping_ratio: 0.7}
hydraulics:
  supply_pressure: 7.6e6
  piston_area: 6.3335e-4
  annulus_area: 6.3335e-4
object:
  stiffness: 5300.0
  free_length: 0.22
sensors:
  load_cell_filter_rad_s: 25.0
  encoder_resolution: 2.5e-5
imperfections:
  start_skew_s: [0.0, 0.02]
  encoder_bias: [0.0, 0.0]
  # ram 2's reading slips 0.4 mm per metre of stroke travelled (-0.02 mm/s on
  # average on the 0.25 Hz, 50 mm sine; none while the rams dwell)
  encoder_slip: [0.0, -4.0e-4]
learn:
  rate_hz: 80.0
  # Sec. 3: lambda is chosen from the object's compliance so that exploration
  # modulates the force by about 3 N (1 mm at 3 kN/m): 3 / 5.3 mm at 5.3 kN/m.
  exploration_scale: 0.566
  safety: reinit
sim:
  dt: 0.00125
