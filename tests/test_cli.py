"""``python -m hydromj.train`` as a user runs it: subprocesses, outputs, errors.

Each command runs with a temporary directory as cwd and the caller's
environment, so it imports the hydromj that the suite imports (the installed
package in CI; see tests/test_installed.py) and nothing depends on being
started from the repository root.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

PHASE_KEYS = {
    "t_start_s",
    "t_end_s",
    "rms_force_N",
    "peak_abs_force_N",
    "p2p_force_N",
    "mean_force_N",
    "internal_rms_force_N",
    "internal_peak_force_N",
    "internal_p2p_force_N",
    "cell_rms_force_N",
    "sharing_target",
    "tracking_rms_m",
}
PER_RAM_KEYS = {"cell_rms_force_N", "sharing_target", "sharing", "tracking_rms_m"}


def _env(pythonpath: str | None = None) -> dict[str, str]:
    """The caller's environment (``pythonpath``: put just that on PYTHONPATH)."""
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    env["MPLBACKEND"] = "Agg"
    env.pop("PYTHONSTARTUP", None)
    return env


def _train(args, cwd, pythonpath=None, timeout=120, wait=True):
    cmd = [sys.executable, "-m", "hydromj.train", *args]
    proc = subprocess.Popen(
        cmd, cwd=cwd, env=_env(pythonpath), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    if not wait:
        return proc
    out, err = proc.communicate(timeout=timeout)
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def _check_outputs(outdir: Path, stdout: str, n_trials: int, seconds: float) -> dict:
    assert outdir.is_dir()
    assert str(outdir.resolve()) in stdout
    for name in ("metrics.json", "run.png", "config.yaml"):
        assert (outdir / name).is_file() and (outdir / name).stat().st_size > 0, name
    assert (outdir / "run.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    metrics = json.loads((outdir / "metrics.json").read_text())
    assert {"phases", "config", "wall_s"} <= set(metrics)
    assert metrics["wall_s"] > 0
    assert set(metrics["phases"]) == {"baseline"}  # learn=false
    base = metrics["phases"]["baseline"]
    assert PHASE_KEYS <= set(base)
    assert base["t_start_s"] == 0.0 and base["t_end_s"] == seconds
    assert metrics["config"]["task"]["baseline_s"] == seconds
    assert metrics["config"]["trials"] == n_trials
    values = {}
    for key in set(base) - {"t_start_s", "t_end_s"}:  # every per-trial value
        v = base[key]
        if n_trials == 1:
            if key in PER_RAM_KEYS:
                assert isinstance(v, list) and len(v) == 2 and all(isinstance(x, float) for x in v), key
            else:
                assert isinstance(v, float), key
            v = [v]
        else:
            assert isinstance(v, list) and len(v) == n_trials, key
            if key in PER_RAM_KEYS:
                assert all(isinstance(row, list) and len(row) == 2 for row in v), key
        values[key] = v
    for i in range(n_trials):
        # Two rams: the internal force is the load cell's (unfiltered here), both cells read it.
        assert values["internal_rms_force_N"][i] == pytest.approx(values["rms_force_N"][i], rel=1e-12)
        assert values["cell_rms_force_N"][i] == pytest.approx([values["rms_force_N"][i]] * 2, rel=1e-12)
        assert values["sharing_target"][i] == pytest.approx([0.5, 0.5], rel=1e-9)
        rms, peak = values["rms_force_N"][i], values["peak_abs_force_N"][i]
        mean, p2p = values["mean_force_N"][i], values["p2p_force_N"][i]
        # Invariants of any force signal, and the baseline is compressive.
        assert abs(mean) <= rms <= peak
        assert 0 < p2p <= 2 * peak
        assert mean < 0
        assert 5.0 < peak < 40.0
    return values


def test_cli_smoke_single_trial(tmp_path):
    outdir = tmp_path / "out"
    res = _train(["task=sine", "learn=false", "task.baseline_s=2", f"outdir={outdir}"], cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    _check_outputs(outdir, res.stdout, 1, 2.0)
    # Nothing else was written in the cwd (no stray outputs/ or logs).
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_cli_smoke_three_trials(tmp_path):
    outdir = tmp_path / "out3"
    res = _train(["task=sine", "learn=false", "task.baseline_s=2", "trials=3", f"outdir={outdir}"], cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    values = _check_outputs(outdir, res.stdout, 3, 2.0)
    # P control only and identical rigs: the three trials are the same run.
    for key, v in values.items():
        assert v[1] == pytest.approx(v[0], rel=1e-12) and v[2] == pytest.approx(v[0], rel=1e-12), key


BAD_INPUTS = {
    "task=nope": "task",
    "comm=maybe": "comm",
    "object.stiffness=-1": "object.stiffness",
    "object.stiffness=0": "object.stiffness",
    "sim.dt=0.003": "sim.dt",
    "sim.dt=0.005": "sim.dt",
    "task.amplitude=0.5": "task.amplitude",
    "control.kp=0": "control.kp",
    "control.kp=-3": "control.kp",
    # Found in review (each used to give a traceback, or to run):
    "seed=-5": "seed=-5",
    "task.frequency_hz=-1": "task.frequency_hz",
    "task.amplitude=nan": "task.amplitude",
    "object.stiffness=1e12": "object.stiffness",  # the springs' stability limit at sim.dt (rig.spring_timestep_limit)
    "trials=1000000": "trials=1000000",
    "outdir=/proc/hydromj/out": "outdir=/proc/hydromj/out",
    "agent=pid": "agent=pid",
    "comm.period_s=1e-9": "comm.period_s=1e-09: must be a whole multiple",  # shorter than the learning period
}


@pytest.fixture(scope="module")
def bad_runs(tmp_path_factory):
    """All bad-input commands, a few at a time (they only fail fast)."""
    root = tmp_path_factory.mktemp("bad")
    width = max(2, os.cpu_count() or 2)
    pending = list(enumerate(BAD_INPUTS))
    running, results = {}, {}
    while pending or running:
        while pending and len(running) < width:
            i, arg = pending.pop(0)
            cwd = root / f"case{i}"
            cwd.mkdir()
            outdir = cwd / "out"
            args = ["learn=false", "task.baseline_s=1", f"outdir={outdir}", arg]  # the arg's outdir wins
            running[arg] = (cwd, outdir, _train(args, cwd, wait=False))
        arg = next(iter(running))
        cwd, outdir, proc = running.pop(arg)
        out, err = proc.communicate(timeout=120)
        results[arg] = (cwd, outdir, proc.returncode, out, err)
    return results


@pytest.mark.parametrize("arg", list(BAD_INPUTS))
def test_cli_bad_input_one_line_error(bad_runs, arg):
    cwd, outdir, rc, out, err = bad_runs[arg]
    key = BAD_INPUTS[arg]
    assert rc == 2, "the README promises exit status 2 for bad input"
    assert "Traceback" not in err and "Traceback" not in out
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].strip(), err
    assert key in lines[0]
    assert not outdir.exists()
    assert list(cwd.iterdir()) == []  # no partial/staged folder either


@pytest.mark.parametrize("rig", [["task=sine"], ["rig=two_arms", "task=carry"]], ids=["rams", "arms"])
def test_render_true_writes_a_video(tmp_path, rig):
    """``render=true`` writes video.mp4 of trial 0 (needs an off-screen GL backend)."""
    from hydromj.glbackend import BACKENDS, probe_gl_backend

    if not any(probe_gl_backend(b) is None for b in BACKENDS):
        if os.environ.get("CI") == "true":
            pytest.fail("no off-screen GL backend in CI (see .ci/run's apt packages)")
        pytest.skip("no off-screen GL backend (EGL or OSMesa) on this machine")
    out = tmp_path / "video-run"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "hydromj.train",
            *rig,
            "learn=false",
            "task.baseline_s=1",
            "render=true",
            "video.width=160",
            "video.height=120",
            "video.fps=20",
            f"outdir={out}",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={k: v for k, v in os.environ.items() if k != "MUJOCO_GL"},
    )
    assert proc.returncode == 0, proc.stderr
    import imageio.v2 as iio

    reader = iio.get_reader(out / "video.mp4")
    frames = [f for f in reader]
    assert len(frames) == 20 and frames[0].shape == (120, 160, 3)


def test_a_full_disk_is_one_error_and_earlier_results_survive(tmp_path):
    """A file-size limit (as a full disk) mid-write: exit 1, one line, the previous results untouched."""
    import resource

    outdir = tmp_path / "out"
    args = ["task=sine", "learn=false", "task.baseline_s=1", f"outdir={outdir}"]
    first = _train(args, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    before = (outdir / "metrics.json").read_bytes()

    def small_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))  # run.png and the MCAP need more

    proc = subprocess.run(
        [sys.executable, "-m", "hydromj.train", *args, "task.baseline_s=2"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        preexec_fn=small_files,
        env={**_env(), "PYTHONDONTWRITEBYTECODE": "1"},
    )
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert (
        len(lines) == 1 and lines[0].startswith(f"error: writing results to {outdir}") and "nothing written" in lines[0]
    )
    assert (outdir / "metrics.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no staged leftovers


def test_kill_9_at_any_moment_never_leaves_partial_results(tmp_path):
    """SIGKILL at fixed moments of a run: its outdir either does not exist or holds complete results."""
    import json
    import signal
    import time

    outdir = tmp_path / "out"
    args = ["task=sine", "learn=false", "task.baseline_s=3", f"outdir={outdir}"]
    for delay in (0.3, 1.0, 1.8, 2.6, 3.4):
        proc = _train(args, cwd=tmp_path, wait=False)
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=60)
        if outdir.exists():
            metrics = json.loads((outdir / "metrics.json").read_text())
            assert {"phases", "config", "wall_s"} <= set(metrics)
            assert (outdir / "run.png").stat().st_size > 0 and (outdir / "config.yaml").is_file()
        visible = [p.name for p in tmp_path.iterdir() if not p.name.startswith(".")]
        assert visible in ([], ["out"])  # staged folders are hidden and never renamed into place half-done


@pytest.mark.parametrize(
    "module, key, override",
    [
        ("hydromj.train", "task.baseline_s=10.0", "task.baseline_s=3"),
        ("hydromj.study", "study.block_trials=250", "study.block_trials=7"),
        ("hydromj.compare", "rl_seeds=5", "rl_seeds=3"),
        ("hydromj.deploy", "deploy.max_correction_m=0.1", "deploy.mode=realtime"),
    ],
)
def test_every_command_has_help_and_cfg_job(tmp_path, module, key, override):
    """``--help`` lists every key with its default and meaning; ``--cfg job`` prints the config and runs nothing."""
    helped = subprocess.run(
        [sys.executable, "-m", module, "--help"], cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=120
    )
    assert helped.returncode == 0, helped.stderr
    assert key in helped.stdout and "Keys (key=default" in helped.stdout
    keys_part = helped.stdout.split("Keys (key=default", 1)[1]
    listed = [
        line.strip().split("=")[0]
        for line in keys_part.splitlines()
        if line.startswith("    ") and "=" in line and not line.startswith("        ")
    ]
    assert len(listed) >= 8 and len(listed) == len(set(listed))
    shown = subprocess.run(
        [sys.executable, "-m", module, "--cfg", "job", override],
        cwd=tmp_path,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert shown.returncode == 0, shown.stderr
    name, value = override.split("=")
    assert f"{name.split('.')[-1]}: {value}" in shown.stdout  # the override, composed
    assert list(tmp_path.iterdir()) == []  # nothing run, nothing written
    bad = subprocess.run(
        [sys.executable, "-m", module, "--cfg", "job", "nope=1"],
        cwd=tmp_path,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "nope" in bad.stderr


def test_a_command_ends_with_its_status_after_its_exit_handlers():
    """``hydromj.cli.end_process`` (what every ``python -m hydromj.*`` calls last): the status is the process's
    exit code, and ``atexit`` handlers (temporary folders, recorders) still run."""
    code = (
        "import atexit, gc; from hydromj.cli import end_process; "
        "atexit.register(lambda: print('handler ran, frozen', gc.get_freeze_count() > 0)); end_process(3)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 3
    assert proc.stdout.strip() == "handler ran, frozen True"


def test_dash_h_is_help():
    """``-h`` is ``--help``: the same text, exit 0, nothing run or written."""
    runs = {
        flag: subprocess.run(
            [sys.executable, "-m", "hydromj.train", flag], env=_env(), capture_output=True, text=True, timeout=120
        )
        for flag in ("-h", "--help")
    }
    assert runs["-h"].returncode == 0, runs["-h"].stderr
    assert runs["-h"].stdout == runs["--help"].stdout and "Keys (key=default" in runs["-h"].stdout


def test_a_diverging_simulation_exits_1_not_2(tmp_path, capsys):
    """A run whose simulation diverges is a runtime failure (exit 1, one line naming the cylinder), not bad input.

    No valid config diverges (the checks refuse what would), so the command here steps a real cylinder past
    its stable timestep (3 ms on 20 kg, the check turned off) through the entry routine every command uses.
    """
    import mujoco

    import hydromj
    from hydromj import cli

    spec = mujoco.MjSpec.from_string("""
<mujoco><option timestep="0.003"><flag contact="disable" gravity="disable"/></option>
  <worldbody><body name="rod"><joint name="slide" type="slide" axis="1 0 0" damping="350" limited="false"/>
    <geom type="box" size="0.05 0.05 0.05" mass="20"/></body></worldbody>
  <actuator><general name="ram" joint="slide"/></actuator></mujoco>""")
    hydromj.make_force_actuators(spec, ["ram"])
    model = spec.compile()

    def diverge(cfg, rig, outdir) -> int:  # noqa: ARG001
        cylinders = hydromj.HydraulicCylinders(
            model, [hydromj.Cylinder("ram", hydromj.CylinderParameters())], check_timestep=False
        )
        data = mujoco.MjData(model)
        data.qpos[0] = 0.24
        cylinders.reset(data)
        t = np.arange(3000) * 0.003
        cylinders.step(data, (0.24 + 0.2 * np.sin(0.5 * np.pi * t))[:, None, None])
        return 0

    app = cli.App("train", "usage", diverge, lambda cfg: tmp_path / "out")
    status = cli.main(app, ["task=sine", f"outdir={tmp_path / 'out'}"])
    err = capsys.readouterr().err
    assert status == 1
    assert err.startswith("error: simulation diverged: cylinder 'ram' of rig 0 at t=") and err.count("\n") == 1
