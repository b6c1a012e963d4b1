# @package _global_
# Sinusoidal formation-constrained references of the paper's simulations,
# Eqs. 11-12: x1d = 200 sin(0.5 pi t) + 240 mm, x2d = 200 sin(0.5 pi t) + 360 mm.
# Protocol of Sec. 4.2: 10 s P control only, 30 s learning, 10 s exploiting.
task:
  name: sine
  profile: sine
  amplitude: 0.2        # m
  frequency_hz: 0.25    # 0.5 pi rad/s
  offsets: null         # each ram's centre: the rig's rest positions (240 and 360 mm on rig.xml)
  baseline_s: 10.0
  learn_s: 30.0
  exploit_s: 10.0
