"""MCAP recording: every field of every message against the run's own traces and learner signals."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mcap.reader import make_reader
from numpy.testing import assert_allclose

from hydromj import config
from hydromj.recording import RAM_FIELDS, McapRecorder
from hydromj.runner import run


class _Signals:
    """Keeps what the learners reported each period (the recorder's source)."""

    def __init__(self) -> None:
        self.agent: list[dict] = []
        self.phase: list[str] = []

    def on_period(self, record) -> None:
        self.agent.append({k: v.copy() for k, v in record.agent.items()})
        self.phase.append(record.phase.name)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    cfg = config.compose(
        ["task=sine", "task.baseline_s=0.5", "task.learn_s=1", "task.exploit_s=0.5", "comm=true", "trials=2", "seed=4"]
    )
    path = tmp_path_factory.mktemp("mcap") / "recording.mcap"
    decimation = 3  # not a divisor of the 10 steps of a period: the grid runs across periods
    recorder = McapRecorder(path, n_trials=2, n_rams=2, decimation=decimation)
    signals = _Signals()
    result = run(cfg, observers=[recorder, signals], progress=False, trace_rigs=(0, 1))
    recorder.close()
    messages: dict[str, list[dict]] = {}
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            messages.setdefault(channel.topic, []).append(json.loads(message.data))
    return cfg, result, signals, messages, decimation


def test_messages_lie_on_a_fixed_grid(recorded):
    cfg, result, _, messages, decimation = recorded
    dt = float(cfg.sim.dt)
    n_steps = result.trace["t"].size
    expected_t = dt * np.arange(0, n_steps, decimation)
    assert set(messages) == {f"/trial{b}/{n}" for b in (0, 1) for n in ("object", "ram1", "ram2")}
    for topic, msgs in messages.items():
        assert_allclose([m["t_s"] for m in msgs], expected_t, atol=1e-12, err_msg=topic)


def test_every_field_equals_the_run(recorded):
    cfg, result, signals, messages, decimation = recorded
    tr = result.trace
    n_sub = config.substeps(cfg)
    agent_field = {
        "reward": "reward",
        "reward_estimate": "r_hat",
        "sigma_mm": "sigma_mm",
        "mu_mm": "mu_mm",
        "penalty": "penalty",
    }
    for b in (0, 1):
        for i, msg in enumerate(messages[f"/trial{b}/object"]):
            k = i * decimation
            assert msg["force_N"] == tr["force"][k, b, 0]
            assert msg["spring_forces_N"] == tr["springs"][k, b].tolist()
            assert msg["phase"] == signals.phase[k // n_sub]
        for r in (0, 1):
            for i, msg in enumerate(messages[f"/trial{b}/ram{r + 1}"]):
                k = i * decimation
                pos, ref, dx = tr["position"][k, b, r], tr["reference"][k, b, r], tr["correction"][k, b, r]
                assert set(msg) == {"t_s", *RAM_FIELDS}
                assert msg["position_m"] == pos and msg["reference_m"] == ref and msg["correction_m"] == dx
                assert msg["load_cell_N"] == tr["force"][k, b, r]
                assert_allclose(msg["tracking_error_m"], ref - pos, rtol=1e-12, atol=1e-15)
                assert_allclose(msg["actuator_error_m"], ref + dx - pos, rtol=1e-12, atol=1e-15)
                agent = signals.agent[k // n_sub]
                for field, name in agent_field.items():
                    if name in agent:
                        assert msg[field] == pytest.approx(float(agent[name][b, r]), rel=1e-12, abs=1e-15), field
                    else:
                        assert msg[field] is None, field  # the baseline has no learner
    # The learner signals are really there, and differ from each other.
    learning = [m for m in messages["/trial0/ram1"] if m["reward"] is not None]
    assert learning and any(m["penalty"] > 0 for m in learning)
    assert any(m["reward_estimate"] != m["sigma_mm"] for m in learning)
