"""Short learning runs: reproducibility, batching, safety, recordings, checkpoints."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import torch
from numpy.testing import assert_allclose, assert_array_equal

from hydromj import config
from hydromj.checkpoint import load_checkpoint
from hydromj.learning import LearningLoop
from hydromj.recording import read_topics
from hydromj.runner import run

SHORT = ["task=sine", "task.baseline_s=1", "task.learn_s=2", "task.exploit_s=1"]


def _run(*overrides: str):
    return run(config.compose(SHORT + list(overrides)), progress=False)


def _exploit(result, key="rms_force_N"):
    return np.asarray(result.phases["exploit"][key])


def test_same_seed_same_metrics_different_seed_differs():
    a = _run("seed=3", "trials=2")
    b = _run("seed=3", "trials=2")
    c = _run("seed=4", "trials=2")
    for phase in ("learning", "exploit"):
        for key, value in a.phases[phase].items():
            assert_array_equal(value, b.phases[phase][key], err_msg=f"{phase}.{key}")
    assert not np.allclose(_exploit(a), _exploit(c))
    assert not np.allclose(_exploit(a)[0], _exploit(a)[1]), "trials of one batch must differ"


def test_trial_results_do_not_depend_on_batch_size():
    small = _run("seed=7", "trials=2", "comm=true")
    large = _run("seed=7", "trials=5", "comm=true")
    for key in ("rms_force_N", "c1", "p2p_force_N"):
        assert_allclose(_exploit(small, key), _exploit(large, key)[:2], rtol=1e-12, atol=1e-12)


def test_learning_reduces_force_below_baseline():
    result = _run("seed=0", "trials=6", "task.baseline_s=4", "task.learn_s=20", "task.exploit_s=4")
    baseline = np.asarray(result.phases["baseline"]["rms_force_N"])
    assert np.median(_exploit(result)) < 0.2 * baseline[0]
    # 20 s is short: a trial may still be stuck (docs/modelling.md); most are not.
    assert np.sum(_exploit(result) < 0.5 * baseline) >= 5


def test_no_learning_means_zero_corrections_and_paper_baseline():
    result = run(config.compose(["task=sine", "learn=false", "task.baseline_s=2"]), progress=False)
    assert list(result.phases) == ["baseline"]
    assert np.all(result.trace["correction"] == 0.0)


def test_safety_rules_count_interventions():
    # A tiny F_max makes every rule fire often; "none" never intervenes.
    base = ["seed=1", "trials=3", "reward.max_force=8", "task.baseline_s=2"]  # |F| ~ 22 N at 2 s
    none = _run(*base, "learn.safety=none")
    reinit = _run(*base, "learn.safety=reinit")
    rollback = _run(*base, "learn.safety=rollback")
    assert np.all(none.extra["reinits"] == 0)
    assert none.extra["runaway"].all(), "with F_max below the force every trial counts as a runaway"
    assert reinit.extra["reinits"].sum() > 0
    assert rollback.extra["reinits"].sum() > 0


def test_mcap_reads_back_with_expected_channels_and_counts(tmp_path):
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "hydromj.train",
        *SHORT,
        "comm=true",
        "record.rate_hz=50",
        "record.trials=2",
        "trials=2",
        f"outdir={out}",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    counts = read_topics(out / "recording.mcap")
    expected = {f"/trial{b}/{name}": 4 * 50 for b in (0, 1) for name in ("object", "ram1", "ram2")}
    expected.update({f"/trial{b}/cylinder/ram{k}_cylinder": 4 * 100 for b in (0, 1) for k in (1, 2)})  # per period
    assert counts == expected
    from mcap.reader import make_reader

    with open(out / "recording.mcap", "rb") as f:
        reader = make_reader(f)
        schemas = {s.name: s for s in reader.get_summary().schemas.values()}
        assert set(schemas) == {"hydromj.Object", "hydromj.Ram", "hydromj.Cylinder"}
        assert all(s.encoding == "jsonschema" for s in schemas.values())
        fields = json.loads(schemas["hydromj.Ram"].data)["properties"]
        for name in ("position_m", "reference_m", "correction_m", "reward", "reward_estimate", "sigma_mm"):
            assert name in fields
        last = None
        for _, _channel, message in reader.iter_messages(topics=["/trial0/ram1"]):
            last = json.loads(message.data)
        assert last["t_s"] == pytest.approx(3.98)
        assert last["reward"] is not None and 0.0 <= last["reward_estimate"] <= 1.0
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["phases"]) == {"baseline", "learning", "exploit"}
    assert len(metrics["phases"]["exploit"]["c1"]) == 2 and len(metrics["runaway"]) == 2
    assert metrics["summary"]["runaways"] == 0


def _sigmoid(x):
    return 1.0 / (1.0 + np.exp(-x))


@pytest.mark.parametrize("seed", [0, 1, 4])
def test_checkpoint_round_trip(tmp_path, seed):
    """Weights written by a run are the weights a later run starts from, in every trial.

    Checked exactly, whatever the seed: the later run exploits with dx = mu
    (``learn.exploit_noise=false``, no learning), so its first correction is
    K_n mu(F(t), F(t - dt)) of the saved control network, computed here with numpy.
    """
    out = tmp_path / "trained"
    proc = subprocess.run(
        [sys.executable, "-m", "hydromj.train", *SHORT, f"seed={seed}", "record.mcap=false", f"outdir={out}"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    saved = load_checkpoint(out)["weights"]
    cfg = config.compose(SHORT + [f"init_from={out}", "trials=3"])
    loop = LearningLoop(cfg, 3, 2)
    for k, v in saved.items():
        for b in range(3):
            assert torch.equal(loop.agent.team.weights[k][b].detach(), v[0]), k
    later = config.compose(
        [
            "task=sine",
            "task.baseline_s=1",
            "task.learn_s=0",
            "task.exploit_s=0.5",
            f"init_from={out}",
            "learn.exploit_noise=false",
        ]
    )
    result = run(later, progress=False)
    w = {k: v[0].numpy() for k, v in saved.items()}
    force = result.trace["force"][:, 0, 0]
    x = np.array([1.0, force[999], force[989]])  # the last samples of the baseline's last two periods
    m = int(later.learn.hidden_control)
    for r in range(2):
        mu = w["w1"][r, :m] @ _sigmoid(w["w0"][r] @ x) + w["w1"][r, m]
        assert_allclose(result.trace["correction"][1000, 0, r], 1e-3 * mu, rtol=1e-10)


def test_checkpoint_of_another_shape_is_one_line(tmp_path):
    """A checkpoint with other hidden sizes or trial counts, or a file that is not one: exit 2, one line."""
    out = tmp_path / "trained"
    assert (
        subprocess.run(
            [sys.executable, "-m", "hydromj.train", *SHORT, "trials=2", "record.mcap=false", f"outdir={out}"],
            capture_output=True,
            text=True,
            cwd=tmp_path,
        ).returncode
        == 0
    )
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint at all")
    for overrides, key in (
        (["learn.hidden_control=6"], "hidden_control"),
        (["trials=3"], "trials"),
        ([f"init_from={junk}"], "not a hydromj checkpoint"),
    ):
        args = [*SHORT, f"init_from={out}", *overrides, f"outdir={tmp_path / 'o'}"]
        proc = subprocess.run(
            [sys.executable, "-m", "hydromj.train", *args], capture_output=True, text=True, cwd=tmp_path
        )
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and "init_from" in lines[0] and key in lines[0], proc.stderr
        assert not (tmp_path / "o").exists()


def test_bad_init_from_is_one_line(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "hydromj.train",
            *SHORT,
            f"init_from={tmp_path / 'nothing'}",
            f"outdir={tmp_path / 'o'}",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "init_from" in proc.stderr
    assert not (tmp_path / "o").exists()
