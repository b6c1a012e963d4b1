"""``python -m hydromj.compare``: its contract (keys, columns, files) and its learning-time measure."""

from __future__ import annotations

import csv
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from hydromj import compare


@pytest.mark.parametrize(
    "arg, message",
    [
        ("trails=3", "trails: unknown key; allowed top-level keys: trials, rl_seeds"),
        ("methods=srv,pid", "methods=srv,pid: allowed: p_only, admittance, oracle, srv, srv_comm, ppo, sac"),
        ("cases=moon", "cases=moon: allowed: sine, stiffness, stopstart, chain3, two_arms"),
        ("trials=0", "trials=0: must be >= 1"),
    ],
)
def test_bad_keys_are_one_line_and_exit_2(tmp_path, arg, message):
    proc = subprocess.run(
        [sys.executable, "-m", "hydromj.compare", arg, f"outdir={tmp_path / 'out'}"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"error: {message}" or message in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_a_small_comparison_writes_the_contract_columns(tmp_path):
    out = tmp_path / "cmp"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "hydromj.compare",
            "trials=2",
            "methods=p_only,oracle,srv",
            "cases=sine",
            f"outdir={out}",
            "jobs=2",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    with open(out / "compare.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == list(compare.CSV_COLUMNS)
    assert [r["method"] for r in rows] == ["p_only", "oracle", "srv"]
    by = {r["method"]: r for r in rows}
    assert float(by["oracle"]["exploit_rms_force_N_median"]) < float(by["p_only"]["exploit_rms_force_N_median"]) / 20
    assert by["p_only"]["sharing"] == "nan" and float(by["oracle"]["sharing"]) == 1.0
    assert float(by["srv"]["learning_time_s"]) > 0
    assert (out / "compare.md").is_file() and (out / "compare.png").stat().st_size > 1000
    assert "[3/3]" in proc.stderr  # progress


def test_learning_time_is_the_first_window_at_twice_the_final_rms():
    curve = compare.LearningCurve()
    phase = SimpleNamespace(name="learning")
    # Two rigs, one spring; 100 samples per period; forces that fall as 10 / (1 + t) [N] in rig 0, stay 5 N in rig 1.
    for k in range(50):
        t = 0.1 * k + np.arange(100) * 1e-3
        springs = np.stack([10.0 / (1.0 + t), np.full(100, 5.0)], axis=1)[:, :, None]
        curve.on_period(SimpleNamespace(phase=phase, t=t + 4.0, springs=springs))
    # Window j (1 s) rms of rig 0 is ~10 / (1 + j + 0.5); <= 2.5 N first in window 3 ([3, 4) s): reached at 4 s.
    got = curve.time_to(np.array([2.5, 1.0]))
    assert got[0] == 4.0
    assert np.isnan(got[1])  # never reaches 1 N


@pytest.mark.parametrize("command", [["hydromj.compare"], ["hydromj.study", "study=fig6"]])
def test_an_outdir_that_cannot_be_written_is_one_line_and_exit_2(command, tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", *command, "outdir=/proc/hydromj/out"], capture_output=True, text=True, cwd=tmp_path
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith("error: outdir=/proc/hydromj/out: cannot write there")
    assert "Traceback" not in proc.stderr
