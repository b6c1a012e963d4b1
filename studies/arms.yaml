# @package _global_
# Two hydraulic arms carrying a bar (rig=two_arms, task=carry), learning with
# communication, 100 trials of the paper's protocol; exploit-window internal force
# and c1 per trial, as for Fig. 8.
defaults:
  - override /rig: two_arms
  - override /task: carry
study:
  name: arms
  metric_phase: exploit
  figure: scatter
  block_trials: 50   # two blocks: one per core
comm:
  enabled: true
trials: 100
