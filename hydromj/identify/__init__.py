"""``python -m hydromj.identify``: fit a hydraulic machine's unknown parameters to a recording.

Usage::

    python -m hydromj.identify recording=PATH rig=NAME identify.params=[KEY,...] outdir=DIR

The recording (hydromj's ``recording.mcap``, or a CSV in the layout of
``hydromj.identify.recording``) is replayed on the rig (``rig=...`` plus any
overrides, as in ``hydromj.train``): its references drive the servo loops, and
the positions, load cells and chamber pressures it logged are compared with
what the simulated machine reads. The parameters in ``identify.params`` (config
keys, optionally ``KEY:LOWER:UPPER``) are fitted by a batched screen and bounded
Gauss-Newton, each evaluation one batched simulation of many candidate machines
(``hydromj.identify.fit``). The last ``identify.holdout`` of the recording is
held out and predicted to validate the fit; a recording longer than
``identify.fit_window_s`` (60 s) is fitted on its first 60 s and validated on
the rest.

A recording is checked like any input (exit 2, one line naming the file's
line, column or key): ragged rows, non-numbers, non-finite cells
(``identify.drop_nonfinite_rows=true`` drops those rows), a first time other
than 0 (``identify.shift_time_origin=true``), time stamps not in seconds, a
reference too fast for its sample rate, a start not at rest, pressures off the
control periods' last samples (``identify.drop_off_period_pressures=true``). Default
bounds are narrowed to where ``sim.dt`` is stable.

Writes to ``outdir``: ``identified.yaml`` (each fitted key and its value: give
it to a later run as ``@DIR/identified.yaml``), ``identify.json`` (values,
uncertainties, correlations, validation), ``identify.md`` (the tables) and
``identify.png`` (overlays, residuals, correlations).

Excite the machine with ``task=chirp``: ``python -m hydromj.train rig=NAME
task=chirp learn=false record.rate_hz=200`` records 20 s of a 0.2-8 Hz sweep.
"""
