# @package _global_
# Paper Sec. 4.1: hidden-layer sizes 2..24 in both networks, 100 trials each,
# 90 s of learning, rms F over the whole learning period (the paper: ten hidden
# neurons cut the rms force by at least 65 % on average, and the gain saturates).
study:
  name: hidden_sweep
  metric_phase: learning
  figure: sweep
  sweep_keys: [learn.hidden_control, learn.hidden_estimator]
  sweep_values: [2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24]
  sweep_label: hidden neurons
task:
  baseline_s: 10.0
  learn_s: 90.0
  exploit_s: 0.0
comm:
  enabled: false
trials: 100
