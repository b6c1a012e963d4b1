# @package _global_
# Excitation for system identification (python -m hydromj.identify): every ram
# follows the same linear sweep about its rest position, x_d = offset +
# amplitude sin(phi(t)), from 0.2 Hz at t = 0 to 8 Hz at the end of the
# baseline, which is the whole recording of a `learn=false` run:
#   python -m hydromj.train rig=experimental task=chirp learn=false
# 8 mm keeps the valve command inside the amplifier's +/- 10 V on the
# experimental rig at 8 Hz, where the position loop lags and the oil columns
# and spools take part (the paper's 0.25 Hz sine barely moves them).
task:
  name: chirp
  profile: chirp
  amplitude: 0.008
  sweep_start_hz: 0.2
  sweep_end_hz: 8.0
  offsets: null
  baseline_s: 20.0
  learn_s: 30.0
  exploit_s: 10.0
