"""Off-screen rendering (``hydromj.render``, ``hydromj.glbackend``): frames, overlay, colours, MP4.

MuJoCo picks its OpenGL backend once, when it is first imported, and the other
test modules import it in this pytest process before this one runs. So the
rendering happens in a subprocess: this file run as a script, which calls
``select_gl_backend()`` before importing mujoco, renders a P-control run of the
sine task and writes what it rendered (arrays, MP4s, a JSON of facts) into a
folder; the tests below check that folder. Without a working backend they
skip, except under ``CI=true``: ``.ci/run`` installs Mesa's EGL and OSMesa, so
there a missing backend is a failure.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hydromj import glbackend

W, H = 320, 240  # small frames keep the suite fast
DT = 1e-3
N_STEPS = 600  # 0.6 s of the 0.25 Hz, 0.2 m sine: the rod ends move ~0.16 m
SNAP_EVERY = 100
VIDEO_FRAMES = 12
NO_GL = 77  # worker exit status: no OpenGL backend


# ---------------------------------------------------------------- the worker


def _worker(out: Path) -> int:
    """Render everything the tests check into ``out`` (runs in its own process)."""
    try:
        backend = glbackend.select_gl_backend()
    except RuntimeError as exc:
        (out / "no_gl.txt").write_text(str(exc))
        return NO_GL

    import imageio.v2 as imageio
    from support import paper_simulator, reset_at

    from hydromj import config
    from hydromj.reference import sine
    from hydromj.render import RigRenderer, VideoRecorder
    from hydromj.runner import PeriodRecord, Phase, run
    from hydromj.simulator import RigSimulator

    def make_sim(n_rigs: int) -> RigSimulator:
        return paper_simulator(n_rigs, dt=DT)

    t = np.arange(N_STEPS) * DT
    x_ref = sine(t, amplitude=0.2, frequency_hz=0.25, offsets=[0.24, 0.36])
    info: dict = {"backend": backend, "mujoco_gl": os.environ["MUJOCO_GL"]}
    arrays: dict[str, np.ndarray] = {}

    # 1. P control from rest at the sine reference, a frame every SNAP_EVERY steps.
    sim = make_sim(1)
    kin = sim.rig.kinematics
    reset_at(sim, x_ref[0])
    renderer = RigRenderer(sim.model, sim.data, width=W, height=H)
    info["label_region"] = [[s.start, s.stop] for s in renderer.label_region]
    snaps, forces, positions = [renderer.frame()], [renderer.load_cell_force()], [x_ref[0].tolist()]
    for k in range(0, N_STEPS, SNAP_EVERY):
        force, stroke, _ = sim.step(kin.to_cylinder(x_ref[k : k + SNAP_EVERY])[:, None, :])
        snaps.append(renderer.frame())
        forces.append(renderer.load_cell_force())
        positions.append(kin.to_task(stroke[-1, 0]).tolist())
    arrays["motion"] = np.stack(snaps)
    info["motion_force_N"] = forces
    info["motion_position_m"] = positions

    # 2. Same state, different overlay values / object colours.
    arrays["force_small"] = renderer.frame(force_N=-3.0, time_s=1.0)
    arrays["force_small_again"] = renderer.frame(force_N=-3.0, time_s=1.0)
    arrays["force_large"] = renderer.frame(force_N=-24.0, time_s=1.0)
    arrays["time_later"] = renderer.frame(force_N=-3.0, time_s=2.0)
    arrays["compression"] = renderer.frame(force_N=-25.0, time_s=1.0)
    arrays["tension"] = renderer.frame(force_N=25.0, time_s=1.0)
    renderer.close()

    # 3. Rig 0 of a batch of 3 (the others elsewhere) looks like a lone rig.
    lone, batch = make_sim(1), make_sim(3)
    reset_at(lone, [0.20, 0.40])
    reset_at(batch, [[0.20, 0.40], [0.05, 0.55], [0.40, 0.20]])
    for name, s in (("lone", lone), ("batch", batch)):
        with RigRenderer(s.model, s.data, width=W, height=H) as r:
            arrays[name] = r.frame(force_N=-10.0, time_s=0.5)
    with RigRenderer(batch.model, batch.data, width=W, height=H, rig=1) as r:
        arrays["batch_rig1"] = r.frame(force_N=-10.0, time_s=0.5)
    with RigRenderer(sim.model, sim.data) as r:
        arrays["default_size"] = r.frame()
    try:
        RigRenderer(sim.model, sim.data, camera="nowhere")
    except ValueError as exc:
        info["bad_camera_error"] = str(exc)

    # 4. VideoRecorder fed control periods of 10 steps by hand: live data and posed from the records.
    reset_at(sim, x_ref[0])
    live_path, posed_path = out / "live.mp4", out / "posed.mp4"
    # playback 1/4 real time at 25 fps: a frame every (0.25 / 25) / 0.010 = 1 period.
    live = VideoRecorder(sim.model, sim.data, live_path, fps=25.0, playback_speed=0.25, width=W, height=H)
    posed = VideoRecorder(sim.model, None, posed_path, fps=25.0, playback_speed=0.25, width=W, height=H)
    phase = Phase("baseline", 0.0, 1.0, corrections=False, updates=False)
    first_frame = None
    for k in range(0, VIDEO_FRAMES * 10, 10):
        force, stroke, springs = sim.step(kin.to_cylinder(x_ref[k : k + 10])[:, None, :])
        record = PeriodRecord(
            t=t[k : k + 10],
            phase=phase,
            force=force,
            springs=springs,
            position=kin.to_task(stroke),
            reference=x_ref[k : k + 10],
            correction=np.zeros((1, 2)),
            agent={},
            qpos=sim.rig_qpos(),
        )
        live.on_period(record)
        posed.on_period(record)
        if first_frame is None:
            with RigRenderer(sim.model, sim.data, width=W, height=H) as r:
                first_frame = r.frame(force_N=float(force[-1, 0, 0]), time_s=float(t[k + 9]))
    info["partial_before_close"] = live._partial.exists() and not live_path.exists()
    info["live"] = {"path": str(live.close()), "every": live.every, "fps": live.fps, "frames": live.frames_written}
    info["posed"] = {"path": str(posed.close()), "frames": posed.frames_written}
    arrays["video_first_rendered"] = first_frame

    # 5. As an observer of the real run loop (which builds its own simulator).
    cfg = config.compose(["task=sine", "learn=false", "task.baseline_s=0.5"])
    model = RigSimulator(config.rig_description(cfg), 1, timestep=float(cfg.sim.dt)).model
    run_path = out / "run.mp4"
    with VideoRecorder(model, None, run_path, fps=20.0, width=W, height=H) as recorder:
        result = run(cfg, observers=[recorder], progress=False)
    n_periods = int(round(0.5 / (config.substeps(cfg) * float(cfg.sim.dt))))
    info["run"] = {
        "every": recorder.every,
        "frames": recorder.frames_written,
        "periods": n_periods,
        "peak_abs_force_N": float(np.abs(result.trace["force"]).max()),
    }

    np.savez_compressed(out / "frames.npz", **arrays)
    for name in ("live", "posed", "run"):
        # (list(reader) fails: the reader's len() is inf.)
        reader = imageio.get_reader(out / f"{name}.mp4")
        decoded = np.stack([frame for frame in reader])
        info[name]["size"] = list(reader.get_meta_data()["size"])
        reader.close()
        info[name]["decoded"] = list(decoded.shape)
        np.save(out / f"{name}_decoded.npy", decoded)
    (out / "info.json").write_text(json.dumps(info))
    return 0


# ---------------------------------------------------------------- the tests


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    out = tmp_path_factory.mktemp("render")
    proc = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), str(out)],
        cwd=out,
        env={k: v for k, v in os.environ.items() if k != "PYTHONSAFEPATH"},  # the worker imports tests/support.py
        capture_output=True,
        text=True,
        timeout=600,
    )
    if proc.returncode == NO_GL:
        reason = (out / "no_gl.txt").read_text()
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail(f"CI installs the GL packages, yet: {reason}")
        pytest.skip(reason)
    assert proc.returncode == 0, f"render worker failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}"
    info = json.loads((out / "info.json").read_text())
    with np.load(out / "frames.npz") as npz:
        frames = {k: npz[k] for k in npz.files}
    return {"out": out, "info": info, "frames": frames}


def _outside(image: np.ndarray, region: list[list[int]]) -> np.ndarray:
    """Copy of ``image`` with the overlay panel blacked out."""
    masked = image.astype(np.int16)
    (r0, r1), (c0, c1) = region
    masked[r0:r1, c0:c1] = 0
    return masked


def test_frames_show_a_lit_scene(rendered):
    for frame in rendered["frames"]["motion"]:
        assert frame.shape == (H, W, 3) and frame.dtype == np.uint8
        assert frame.std() > 20.0
        colours = np.unique(frame.reshape(-1, 3) @ np.array([1, 256, 65536]))
        assert colours.size > 100


def _changed(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels whose colour differs clearly (summed |RGB difference| > 30)."""
    return float((np.abs(a.astype(np.int16) - b).sum(axis=-1) > 30).mean())


def test_frames_change_as_the_rams_move(rendered):
    frames = rendered["frames"]["motion"]
    pos = np.array(rendered["info"]["motion_position_m"])
    assert np.abs(pos[-1] - pos[0]).min() > 0.1  # both rod ends really moved
    region = rendered["info"]["label_region"]
    # Thin rods, plates and the object move over a still floor: ~2 % of the pixels.
    assert _changed(_outside(frames[-1], region), _outside(frames[0], region)) > 0.008
    mean_abs = np.abs(_outside(frames[-1], region) - _outside(frames[0], region)).mean()
    assert mean_abs > 0.8
    for a, b in zip(frames[:-1], frames[1:]):  # each snapshot differs from the one before
        assert _changed(_outside(b, region), _outside(a, region)) > 0.003


def test_force_and_time_text_change_only_the_panel(rendered):
    f = rendered["frames"]
    (r0, r1), (c0, c1) = rendered["info"]["label_region"]

    def panel(name):
        return f[name][r0:r1, c0:c1].astype(np.int16)

    assert np.array_equal(panel("force_small"), panel("force_small_again"))  # deterministic
    assert np.abs(panel("force_large") - panel("force_small")).max() > 100
    assert np.abs(panel("time_later") - panel("force_small")).max() > 100
    # The time is only text: the scene itself is untouched.
    region = rendered["info"]["label_region"]
    assert np.array_equal(_outside(f["time_later"], region), _outside(f["force_small"], region))


def test_object_is_blue_in_compression_and_red_in_tension(rendered):
    f = rendered["frames"]
    region = rendered["info"]["label_region"]
    comp, tens = _outside(f["compression"], region), _outside(f["tension"], region)
    changed = np.abs(comp - tens).sum(axis=-1) > 60  # the object's pixels
    assert changed.sum() > 200  # visible: a few hundred pixels at 320x240
    red, blue = 0, 2
    assert (comp[changed, blue] - comp[changed, red]).mean() > 80
    assert (tens[changed, red] - tens[changed, blue]).mean() > 80


def test_other_rigs_of_a_batch_are_hidden(rendered):
    f = rendered["frames"]
    assert np.abs(f["batch"].astype(np.int16) - f["lone"]).max() <= 2
    # Rig 1 (posed elsewhere) is drawn when asked for.
    assert np.abs(f["batch_rig1"].astype(np.int16) - f["batch"]).mean() > 1.0


def test_default_frame_and_camera_errors(rendered):
    assert rendered["frames"]["default_size"].shape == (480, 640, 3)
    message = rendered["info"]["bad_camera_error"]
    assert "nowhere" in message and "rig0/front" in message and "\n" not in message


def test_video_reads_back_with_its_frames(rendered):
    info = rendered["info"]["live"]
    assert info["every"] == 1 and info["frames"] == VIDEO_FRAMES
    assert info["fps"] == pytest.approx(25.0)
    assert info["size"] == [W, H]
    assert tuple(info["decoded"]) == (VIDEO_FRAMES, H, W, 3)
    assert rendered["info"]["partial_before_close"]
    assert not list(rendered["out"].glob("*.partial.mp4"))
    decoded = np.load(rendered["out"] / "live_decoded.npy").astype(np.int16)
    # H.264 is lossy, but the first frame is the first period's picture.
    assert np.abs(decoded[0] - rendered["frames"]["video_first_rendered"]).mean() < 4.0
    assert _changed(decoded[-1], decoded[0]) > 0.005  # and the video moves


def test_video_posed_from_records_matches_live_data(rendered):
    live = np.load(rendered["out"] / "live_decoded.npy").astype(np.int16)
    posed = np.load(rendered["out"] / "posed_decoded.npy").astype(np.int16)
    assert live.shape == posed.shape
    assert np.abs(live - posed).mean() < 0.5


def test_video_recorder_observes_the_run_loop(rendered):
    info = rendered["info"]["run"]
    # 20 fps in real time with 10 ms periods: a frame every 5 periods.
    assert info["every"] == 5
    assert info["frames"] == -(-info["periods"] // 5)
    assert tuple(info["decoded"]) == (info["frames"], H, W, 3)
    assert info["peak_abs_force_N"] > 0.0


# --------------------------------------------------- backend selection (no GL needed)


def test_select_respects_mujoco_gl_already_set(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    monkeypatch.setattr(glbackend, "probe_gl_backend", lambda *a, **k: pytest.fail("probed"))
    assert glbackend.select_gl_backend() == "osmesa"


def test_select_refuses_once_mujoco_is_imported(monkeypatch):
    import mujoco  # noqa: F401  (in this process: the backend is chosen)

    monkeypatch.delenv("MUJOCO_GL", raising=False)
    with pytest.raises(RuntimeError, match="before mujoco is imported"):
        glbackend.select_gl_backend()
    assert "MUJOCO_GL" not in os.environ


def test_select_falls_back_and_names_packages_when_nothing_works(monkeypatch):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setattr(glbackend, "_MUJOCO_GL_MODULE", "not.imported.module")
    tried = []

    def broken(backend, **_):
        tried.append(backend)
        return f"{backend} library not found"

    monkeypatch.setattr(glbackend, "probe_gl_backend", broken)
    with pytest.raises(RuntimeError) as err:
        glbackend.select_gl_backend()
    message = str(err.value)
    assert tried == ["egl", "osmesa"]
    assert "\n" not in message
    for needle in ("MUJOCO_GL=egl", "MUJOCO_GL=osmesa", "libegl1", "libosmesa6"):
        assert needle in message
    assert "MUJOCO_GL" not in os.environ


def test_select_tries_preferred_first_and_sets_the_variable(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "")
    monkeypatch.setattr(glbackend, "_MUJOCO_GL_MODULE", "not.imported.module")
    tried = []

    def only_egl(backend, **_):
        tried.append(backend)
        return None if backend == "egl" else "no"

    monkeypatch.setattr(glbackend, "probe_gl_backend", only_egl)
    assert glbackend.select_gl_backend("osmesa") == "egl"
    assert tried == ["osmesa", "egl"]
    assert os.environ["MUJOCO_GL"] == "egl"
    with pytest.raises(ValueError, match="allowed: egl, osmesa"):
        monkeypatch.setenv("MUJOCO_GL", "")
        glbackend.select_gl_backend("vulkan")


def test_probe_reports_a_broken_backend():
    reason = glbackend.probe_gl_backend("no-such-backend")
    assert reason is not None and "no-such-backend" in reason


if __name__ == "__main__":
    sys.exit(_worker(Path(sys.argv[1])))
