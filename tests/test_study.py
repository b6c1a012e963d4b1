"""Monte Carlo studies: chunked + merged and resumed runs equal a single run."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

SMALL = ["study=fig6", "trials=8", "study.block_trials=2", "task.baseline_s=1", "task.learn_s=2", "task.exploit_s=1"]


def _study(*args: str, cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
    proc = subprocess.run(
        [sys.executable, "-m", "hydromj.study", *args], capture_output=True, text=True, cwd=cwd, timeout=600
    )
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The small study, uninterrupted, one process."""
    out = tmp_path_factory.mktemp("ref") / "study"
    _study(*SMALL, "study.workers=1", f"outdir={out}", cwd=out.parent)
    return out


def test_trial_i_of_a_study_is_trial_i_of_a_batched_run(reference):
    """Blocks of 2 trials, each its own batch: trial i is the same trial as in ``train trials=8``.

    Up to the last bits (a batch of 2 rounds like a batch of 8 only to ~1e-11,
    see test_regression), so compared at 1e-9.
    """
    from hydromj import config
    from hydromj.runner import run

    summary = json.loads((reference / "summary.json").read_text())
    per_trial = summary["conditions"][0]["per_trial"]
    cfg = config.compose(
        [
            "task=sine",
            "comm=false",
            "trials=8",
            "task.baseline_s=1",
            "task.learn_s=2",
            "task.exploit_s=1",
            "record.mcap=false",
        ]
    )
    direct = run(cfg, progress=False)
    for phase in ("learning", "exploit"):
        for key in ("rms_force_N", "c1", "p2p_force_N"):
            assert np.allclose(per_trial[f"{phase}.{key}"], direct.phases[phase][key], rtol=1e-9, atol=0), (
                f"{phase}.{key}"
            )
    rms = per_trial["exploit.rms_force_N"]
    assert len(set(rms)) == 8, "every trial is a different trial"
    reduction = 100.0 * (1.0 - np.asarray(rms) / np.asarray(per_trial["baseline.rms_force_N"]))
    assert np.allclose(per_trial["rms_reduction_pct"], reduction, rtol=1e-12)


def test_blocks_cover_the_trials_once():
    from hydromj import config
    from hydromj.montecarlo import blocks

    cfg = config.compose(
        ["study=hidden_sweep", "trials=7", "study.block_trials=3", "study.sweep_values=[2,4]"], "study_app"
    )
    got = [(b.index, b.condition, b.first, b.count) for b in blocks(cfg)]
    assert got == [(0, 0, 0, 3), (1, 0, 3, 3), (2, 0, 6, 1), (3, 1, 0, 3), (4, 1, 3, 3), (5, 1, 6, 1)]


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


LAUNCHER_PLUGINS = {
    "joblib": "hydra_plugins.hydra_joblib_launcher",
    "submitit_local": "hydra_plugins.hydra_submitit_launcher",
}


@pytest.mark.parametrize("launcher", sorted(LAUNCHER_PLUGINS))
def test_chunked_multirun_merges_to_single_run(reference, tmp_path, launcher):
    pytest.importorskip(LAUNCHER_PLUGINS[launcher], reason=f"the {launcher} launcher needs the cluster extra")
    out = tmp_path / "chunked"
    _study(
        "-m",
        *SMALL,
        "study.n_chunks=3",
        "study.chunk=0,1,2",
        f"hydra/launcher={launcher}",
        f"outdir={out}",
        cwd=tmp_path,
    )
    assert len(list((out / "blocks").glob("*.json"))) == 4
    assert (out / "summary.json").read_bytes() == (reference / "summary.json").read_bytes()
    # The merge step (the plain command on the same outdir) computes nothing and writes the same.
    (out / "summary.json").unlink()
    proc = _study(*SMALL, f"outdir={out}", cwd=tmp_path)
    assert "4 of this invocation's 4 already done" in proc.stderr
    assert (out / "summary.json").read_bytes() == (reference / "summary.json").read_bytes()


def _interrupt_after_first_block(args: list[str], out: Path, cwd: Path, poll_s: float) -> tuple[int, str]:
    """Start ``python -m hydromj.study args``, SIGTERM it once its first block file is in ``out``; (rc, stderr)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "hydromj.study", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 300
    while time.time() < deadline and not list((out / "blocks").glob("*.json")):
        time.sleep(poll_s)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


def test_interrupted_study_resumes_to_same_summary(reference, tmp_path):
    out = tmp_path / "interrupted"
    returncode, err = _interrupt_after_first_block([*SMALL, "study.workers=1", f"outdir={out}"], out, tmp_path, 0.05)
    assert returncode == 130, "an interrupted study exits 130 (128 + SIGINT), claiming no success"
    assert "resume" in err
    done = list((out / "blocks").glob("*.json"))
    assert 1 <= len(done) < 4, "interrupt after the first block and before the last"
    assert not (out / "summary.json").exists()
    proc = _study(*SMALL, "study.workers=1", f"outdir={out}", cwd=tmp_path)
    assert f"{len(done)} of this invocation's 4 already done" in proc.stderr
    assert (out / "summary.json").read_bytes() == (reference / "summary.json").read_bytes()


SWEEP = [
    "study=hidden_sweep",
    "study.sweep_values=[2,4]",
    "trials=4",
    "study.block_trials=2",
    "task.baseline_s=1",
    "task.learn_s=1.5",
    "task.exploit_s=0",
]


def test_a_sweep_interrupted_in_its_first_condition_resumes_to_the_uninterrupted_summary(tmp_path):
    """Two conditions x two blocks: stopped after the first block, resumed, it equals one uninterrupted run.

    Each condition's trials are also checked against a direct run of that
    condition's config, so blocks of one condition can never stand in for
    another's (on resume or otherwise).
    """
    from hydromj import config
    from hydromj.runner import run

    reference = tmp_path / "reference"
    _study(*SWEEP, "study.workers=1", f"outdir={reference}", cwd=tmp_path)
    out = tmp_path / "interrupted"
    returncode, err = _interrupt_after_first_block([*SWEEP, "study.workers=1", f"outdir={out}"], out, tmp_path, 0.02)
    assert returncode == 130 and "resume" in err
    done = sorted(p.name for p in (out / "blocks").glob("*.json"))
    assert 1 <= len(done) < 4 and not (out / "summary.json").exists()
    resumed = _study(*SWEEP, "study.workers=1", f"outdir={out}", cwd=tmp_path)
    assert f"{len(done)} of this invocation's 4 already done" in resumed.stderr
    assert (out / "summary.json").read_bytes() == (reference / "summary.json").read_bytes()
    summary = json.loads((out / "summary.json").read_text())
    assert [c["trials"] for c in summary["conditions"]] == [4, 4]
    for condition, hidden in zip(summary["conditions"], (2, 4)):
        cfg = config.compose(
            [
                f"learn.hidden_control={hidden}",
                f"learn.hidden_estimator={hidden}",
                "trials=2",
                "task.baseline_s=1",
                "task.learn_s=1.5",
                "task.exploit_s=0",
                "record.mcap=false",
            ]
        )
        direct = run(cfg, progress=False, trace_rigs=())
        assert np.allclose(
            condition["per_trial"]["learning.rms_force_N"][:2],
            direct.phases["learning"]["rms_force_N"],
            rtol=1e-9,
            atol=0,
        ), hidden


@pytest.mark.slow
def test_kill_9_at_any_moment_then_resume_gives_the_same_summary(reference, tmp_path):
    """SIGKILL of the whole process tree (parent and workers) at several moments, resuming after each."""
    import os

    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "hydromj.study", *SMALL, "study.workers=2", f"outdir={out}"]
    for blocks_before_kill in (0, 1, 3):
        proc = subprocess.Popen(
            cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
        )
        deadline = time.time() + 300
        while time.time() < deadline and proc.poll() is None:
            if len(list((out / "blocks").glob("*.json"))) >= blocks_before_kill and (
                blocks_before_kill or (out / "study.json").exists()
            ):
                break
            time.sleep(0.02)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
        for block in (out / "blocks").glob("*.json"):
            json.loads(block.read_text())  # every block that exists is complete
        assert not (out / "summary.json").exists() or len(list((out / "blocks").glob("*.json"))) == 4
    _study(*SMALL, "study.workers=2", f"outdir={out}", cwd=tmp_path)
    assert (out / "summary.json").read_bytes() == (reference / "summary.json").read_bytes()
    assert not [p for p in out.rglob(".*") if p.is_file()], "no temporaries left behind"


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


def test_interrupt_that_a_library_turns_into_its_own_error_still_means_resume(tmp_path, monkeypatch, capsys):
    """SIGTERM inside OmegaConf (or any library) can surface as that library's error, not KeyboardInterrupt.

    The block here sends itself SIGTERM and, as OmegaConf may, re-raises the
    interrupt as a ConfigKeyError: the study must still answer with the resume
    message and exit status 130, keeping the blocks already done.
    """
    import os

    from omegaconf.errors import ConfigKeyError

    from hydromj import montecarlo, study

    real = montecarlo.run_block
    calls = []

    def block_then_sigterm(job):
        calls.append(job["index"])
        if len(calls) == 1:
            return real(job)
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)
        except KeyboardInterrupt:
            raise ConfigKeyError("Key 'trials' is not in struct") from None
        raise AssertionError("SIGTERM did not interrupt the block")

    monkeypatch.setattr(montecarlo, "run_block", block_then_sigterm)
    out = tmp_path / "study"
    rc = study.main([*SMALL, "study.workers=1", f"outdir={out}"])
    err = capsys.readouterr().err
    assert rc == 130
    assert "resume" in err and "Traceback" not in err and "ConfigKeyError" not in err
    assert len(list((out / "blocks").glob("*.json"))) == 1
    assert signal.getsignal(signal.SIGTERM) is not montecarlo._interrupt, "the handler is put back"


def test_workers_are_started_early_only_for_a_command_that_will_run_blocks():
    """The worker count the parent prestarts: the default, or study.workers=N; none for --help, --cfg or @FILE."""
    from hydromj.study import _workers_asked

    assert _workers_asked(["study=fig6"]) == 2
    assert _workers_asked(["study=fig6", "study.workers=3", "trials=8"]) == 3
    assert _workers_asked(["study=fig6", "study.workers=1"]) == 1
    for args in (["--help"], ["study=fig6", "--cfg", "job"], ["@identified.yaml"], ["study.workers=x"]):
        assert _workers_asked(args) is None, args


def test_the_study_command_reaches_its_workers_prestart_without_the_compiled_physics():
    """``python -m hydromj.study`` starts its workers right after its own module and the study machinery load:
    they must not import numba, MuJoCo or torch first (each worker imports them itself), nor Hydra (the workers
    import the parent's main module, and only the parent composes)."""
    probe = (
        "import sys; import hydromj.study, hydromj.montecarlo, hydromj.config, hydromj.hydraulics.parameters; "
        "print(' '.join(m for m in ('numba', 'mujoco', 'torch', 'matplotlib', 'hydra') if m in sys.modules))"
    )
    loaded = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout.split()
    assert loaded == []
    import hydromj.hydraulics as hydraulics

    assert callable(hydraulics.ram_rhs) and callable(hydraulics.orifice_flows)  # the compiled models, on first use
