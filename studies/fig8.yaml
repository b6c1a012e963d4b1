# @package _global_
# Paper Fig. 8 (Sec. 4.3): 500 trials with communication at every learning
# instant; c1 over the exploit window should cluster in [0.3, 0.7].
study:
  name: fig8
  metric_phase: exploit
  figure: scatter
comm:
  enabled: true
trials: 500
