# @package _global_
# Experimental sinusoid, paper Eqs. 22-23: x1d = 50 sin(0.5 pi t) + 485 mm,
# x2d = 50 sin(0.5 pi t) + 705 mm. Protocol of Sec. 5.2.2: 30 s learning, then
# 20 s exploiting; a 4 s P-only start (one sine period) precedes them. For the
# P-only benchmark of Fig. 10 run `learn=false task.baseline_s=50`.
# Use with rig=experimental.
task:
  name: sine_rig
  profile: sine
  amplitude: 0.05
  frequency_hz: 0.25
  offsets: null   # the rig's rest positions (485 and 705 mm on rig=experimental)
  baseline_s: 4.0
  learn_s: 30.0
  exploit_s: 20.0
