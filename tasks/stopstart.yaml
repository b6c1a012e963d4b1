# @package _global_
# Generalisation test (Sec. 5.2.3, Figs. 14-15): a trajectory with starting and
# stopping motions and dwells inside both strokes (the paper does not give its
# shape; this one dwells at the centre, +50 mm and -50 mm, with minimum-jerk
# moves, continuous in position, velocity and acceleration; cycle 12 s).
# Networks pretrained 30 s on the sine: init_from=sine_rig_comm/checkpoint.pt, the checkpoint of
# `python -m hydromj.train rig=experimental task=sine_rig comm=true trials=20 outdir=sine_rig_comm`. Then 15 s
# with no learning (exploit), then more learning. Use with rig=experimental
# (and comm=true, as in the paper).
task:
  name: stopstart
  profile: stopstart
  offsets: null   # the rig's rest positions (485 and 705 mm on rig=experimental)
  waypoints: [0.0, 0.05, -0.05]
  move_s: [1.5, 2.0, 1.5]
  dwell_s: [2.0, 2.5, 2.5]
  baseline_s: 2.0
  phase_order: [baseline, exploit, learning]
  exploit_s: 15.0
  learn_s: 30.0
