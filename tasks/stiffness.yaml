# @package _global_
# Stiffer object (Sec. 5.2.3, Fig. 13): the sine of Eqs. 22-23 with the object
# raised 25 % from 5.3 to 6.6 kN/m and the exploration envelope scaled by 0.6,
# sigma = 0.6 (1 - r_hat). Use with rig=experimental (and comm=true, as in the paper).
task:
  name: stiffness
  profile: sine
  amplitude: 0.05
  frequency_hz: 0.25
  offsets: null   # the rig's rest positions (485 and 705 mm on rig=experimental)
  baseline_s: 4.0
  learn_s: 30.0
  exploit_s: 20.0
object:
  stiffness: 6600.0
learn:
  exploration_scale: 0.6
