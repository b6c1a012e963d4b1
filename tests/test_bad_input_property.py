"""Random override sets over many keys, valid and invalid: a run either finishes finite or fails cleanly.

A property-based test (hypothesis, derandomised so the draws are fixed): each
example draws a few ``key=value`` overrides from values that are valid,
borderline or wrong, composes the config and, when it is accepted, runs it
(a short protocol). Allowed outcomes: a ``ConfigError`` with a one-line
message naming one of the drawn keys, a one-line ``SimulationDiverged``, or a
run whose metrics are all finite. Anything else (another exception, a
multi-line message) fails the test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

from hydromj import config  # noqa: E402
from hydromj.runner import run  # noqa: E402
from hydromj.simulator import SimulationDiverged  # noqa: E402

SHORT = ["task.baseline_s=0.2", "task.learn_s=0.2", "task.exploit_s=0.1", "record.mcap=false"]
VALUES: dict[str, list[str]] = {
    "trials": ["0", "-1", "1", "3", "x"],
    "seed": ["-2", "0", "7", "1.5"],
    "sim.dt": ["0", "-0.001", "0.001", "0.0005", "0.003", "0.0007"],
    "object.stiffness": ["-1", "0", "3000", "3e6", "1e12", "nan", "inf"],
    "task.amplitude": ["-0.1", "0", "0.01", "0.5", "nan"],
    "task.frequency_hz": ["-1", "0", "0.25", "3"],
    "control.kp": ["0", "-1", "250", "1e9"],
    "learn.rate_hz": ["0", "100", "37", "-5"],
    "comm": ["true", "false", "maybe"],
    "reward.max_force": ["0", "-1", "100", "1e-9"],
    "hydraulics.supply_pressure": ["0", "-1", "6.9e6", "1e12"],
    "hydraulics.bulk_modulus": ["0", "689e6", "1e3"],
    "agent": ["srv", "oracle", "admittance", "p_only", "nope"],
    "rig": ["simulation", "chain", "nope"],
    "rig.n_rams": ["1", "2", "3", "50"],
    "learn.safety": ["none", "reinit", "rollback", "bogus"],
    "sensors.load_cell_noise": ["-1", "0", "0.5"],
    "task.learn_s": ["-1", "0", "0.2"],
    "comm.drop_prob": ["-0.1", "0.5", "1.5"],
    "learn.exploration_scale": ["-1", "0", "1", "nan"],
    "faults.end_stop.enabled": ["true", "false"],
    "faults.end_stop.start_s": ["0.1", "-1", "nan"],
    "faults.cell_spikes.enabled": ["true", "yes?"],
    "faults.cell_spikes.start_s": ["0.2", "0.45"],
    "faults.comm_delay.enabled": ["true"],
    "faults.weights_nonfinite.enabled": ["true"],
    "faults.weights_nonfinite.start_s": ["0.25", "0.3"],
    "comm.timeout_s": ["0", "0.005", "0.25"],
}

overrides = st.dictionaries(st.sampled_from(sorted(VALUES)), st.just(None), min_size=1, max_size=3).flatmap(
    lambda keys: st.tuples(*[st.sampled_from(VALUES[k]).map(lambda v, k=k: f"{k}={v}") for k in keys]))


def _finite(value) -> bool:
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, np.ndarray) and value.dtype.kind == "f":
        # NaN is how the metrics say "not defined" (c1 without corrections); infinities never.
        return not np.isinf(value).any()
    if isinstance(value, float):
        return not math.isinf(value)
    return True


@settings(max_examples=120, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(overrides)
def test_random_overrides_run_finite_or_fail_in_one_line(drawn):
    keys = [d.split("=")[0] for d in drawn]
    try:
        cfg = config.compose([*SHORT, *drawn])
    except config.ConfigError as exc:
        message = str(exc)
        assert "\n" not in message and message.strip(), message
        assert any(k.split(".")[-1] in message for k in keys) or "=" in message, (drawn, message)
        return
    try:
        result = run(cfg, progress=False, trace_rigs=())
    except SimulationDiverged as exc:
        assert "\n" not in str(exc)
        return
    for phase in result.phases.values():
        assert _finite(phase), (drawn, phase)
    assert np.isfinite(result.trace["t"]).all() if "t" in result.trace else True
