# @package _global_
# Stop-start carrying (the arms' counterpart of task stopstart, paper Sec. 5.2.3):
# the bar dwells at its rest pose, at +0.12 m / +0.03 m up / +0.04 rad, and at
# -0.12 m / level, with minimum-jerk moves between (cycle 12 s). As in the paper's
# generalisation test the learners start from weights pretrained on task=carry
# (init_from=<a carry run>), exploit 15 s, then learn 30 s more. Use with rig=two_arms.
task:
  name: carry_stopstart
  profile: carry_stopstart
  centre: null
  waypoints: [[0.0, 0.0, 0.0], [0.12, 0.03, 0.04], [-0.12, 0.0, 0.0]]
  move_s: [1.5, 2.0, 1.5]
  dwell_s: [2.0, 2.5, 2.5]
  baseline_s: 2.0
  phase_order: [baseline, exploit, learning]
  exploit_s: 15.0
  learn_s: 30.0
