# @package _global_
# Paper Fig. 6 (Sec. 4.2): 500 trials without communication; rms F and the
# correction ratio c1 over the exploit window 40-50 s, per trial.
study:
  name: fig6
  metric_phase: exploit
  figure: scatter
comm:
  enabled: false
trials: 500
