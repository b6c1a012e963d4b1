"""Monte Carlo studies: chunked + merged and resumed runs equal a single run."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

SMALL = ["study=fig6", "trials=8", "study.block_trials=2", "task.baseline_s=1", "task.learn_s=2", "task.exploit_s=1"]


def _study(*args: str, cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "hydromj.study", *args], capture_output=True, text=True, cwd=cwd, timeout=600)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The small study, uninterrupted, one process."""
    out = tmp_path_factory.mktemp("ref") / "study"
    _study(*SMALL, "study.workers=1", f"outdir={out}", cwd=out.parent)
    return out


def test_outputs(reference):
    summary = json.loads((reference / "summary.json").read_text())
    (cond,) = summary["conditions"]
    assert cond["trials"] == 8 and len(cond["per_trial"]["exploit.rms_force_N"]) == 8
    for stat in ("median", "mean", "q1", "q3", "min", "max"):
        assert stat in cond["statistics"]["exploit.rms_force_N"]
    assert {"runaways", "reinits_total"} <= set(cond)
    lines = (reference / "trials.csv").read_text().splitlines()
    assert len(lines) == 9 and "exploit.c1" in lines[0]
    assert (reference / "fig6.png").stat().st_size > 10_000


def test_two_workers_equal_one(reference, tmp_path):
    out = tmp_path / "two"
    _study(*SMALL, "study.workers=2", f"outdir={out}", cwd=tmp_path)
    assert (out / "summary.json").read_bytes() == (reference / "summary.json").read_bytes()


@pytest.mark.parametrize("launcher", ["joblib", "submitit_local"])
def test_chunked_multirun_merges_to_single_run(reference, tmp_path, launcher):
    out = tmp_path / "chunked"
    _study("-m", *SMALL, "study.n_chunks=3", "study.chunk=0,1,2", f"hydra/launcher={launcher}", f"outdir={out}", cwd=tmp_path)
    assert len(list((out / "blocks").glob("*.json"))) == 4
    assert (out / "summary.json").read_bytes() == (reference / "summary.json").read_bytes()
    # The merge step (the plain command on the same outdir) computes nothing and writes the same.
    (out / "summary.json").unlink()
    proc = _study(*SMALL, f"outdir={out}", cwd=tmp_path)
    assert "4 of this invocation's 4 already done" in proc.stderr
    assert (out / "summary.json").read_bytes() == (reference / "summary.json").read_bytes()


def test_interrupted_study_resumes_to_same_summary(reference, tmp_path):
    out = tmp_path / "interrupted"
    proc = subprocess.Popen(
        [sys.executable, "-m", "hydromj.study", *SMALL, "study.workers=1", f"outdir={out}"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    deadline = time.time() + 300
    while time.time() < deadline and not list((out / "blocks").glob("*.json")):
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode != 0, "the interrupted run must not claim success"
    assert "resume" in err
    done = list((out / "blocks").glob("*.json"))
    assert 1 <= len(done) < 4, "interrupt after the first block and before the last"
    assert not (out / "summary.json").exists()
    proc = _study(*SMALL, "study.workers=1", f"outdir={out}", cwd=tmp_path)
    assert f"{len(done)} of this invocation's 4 already done" in proc.stderr
    assert (out / "summary.json").read_bytes() == (reference / "summary.json").read_bytes()


def test_resume_with_other_settings_is_refused(reference, tmp_path):
    proc = _study(*SMALL, "seed=5", f"outdir={reference}", cwd=tmp_path, check=False)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "outdir" in proc.stderr


@pytest.mark.parametrize(
    "args, key",
    [
        (["study=nope"], "study"),
        (["study=fig6", "study.workers=0"], "study.workers"),
        (["study=fig6", "trials=0"], "trials"),
        (["study=fig6", "comm=maybe"], "comm"),
        (["study=fig6", "study.metric_phase=later"], "study.metric_phase"),
        (["study=fig6", "study.frobnicate=1"], "study.frobnicate"),
        (["study=hidden_sweep", "study.sweep_values=[0,2]"], "hidden"),
    ],
)
def test_bad_input_is_one_line(tmp_path, args, key):
    proc = _study(*args, f"outdir={tmp_path / 'o'}", cwd=tmp_path, check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and "Traceback" not in proc.stderr
    assert not (tmp_path / "o").exists()
