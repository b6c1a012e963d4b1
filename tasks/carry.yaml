# @package _global_
# The two arms carry the bar along a planned Cartesian path (hydromj.reference.carry):
# its centre swings +/- 0.15 m along x and +/- 0.04 m in height at 0.25 Hz while its
# axis rocks +/- 0.05 rad; inverse kinematics turns the plan into each cylinder's
# length reference. Protocol of the paper's Sec. 4.2: 10 s P only, 30 s learning,
# 10 s exploiting. Use with rig=two_arms.
task:
  name: carry
  profile: carry
  centre: null        # the rig's rest pose (x = 1.35 m, z = 0.3 m)
  amplitude: 0.15     # m, along x
  lift: 0.04          # m
  tilt: 0.05          # rad
  frequency_hz: 0.25
  baseline_s: 10.0
  learn_s: 30.0
  exploit_s: 10.0
