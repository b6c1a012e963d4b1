"""Frames per second of :class:`hydromj.render.RigRenderer` per OpenGL backend, size and batch.

What is measured, for each off-screen backend that works here (EGL, OSMesa;
each in its own process, since MuJoCo picks the backend when it is imported),
each frame size (``--sizes``, default 320x240 and 640x480) and batch size B
(``--rigs``, default 1 and 100; only rig 0 is drawn):

* **frame()**: ``RigRenderer.frame(force_N, time_s)``, all of it: object
  colour, ``mjv_updateScene``, ``mjr_render``, pixel read-back and flip,
  overlay text;
* **no overlay**: the same with ``overlay=False``;
* **overlay**: the overlay panel (text and force bar) drawn alone, in
  microseconds;
* **video**: :class:`hydromj.render.VideoRecorder` taking a frame every
  control period, H.264 encoding included (imageio-ffmpeg's ffmpeg runs in a
  separate process, so on 2+ cores it overlaps the rendering); B = 1 only.

The rig is posed mid-stroke of the sine task (P control, 1.5 s) and rendered
``--frames`` times after 5 warm-up frames, best of 3; numbers are frames per
wall-clock second. Run from the repository root, in the project's environment::

    python benchmarks/bench_render.py
    python benchmarks/bench_render.py --sizes 640x480 1280x720 --rigs 1 --frames 50
    python benchmarks/bench_render.py --json render.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

# Run as a script from a source checkout (the package need not be installed).
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hydromj import glbackend  # noqa: E402  (imports no mujoco)


def _fps(fn, n: int, repeat: int = 3) -> float:
    """Best of ``repeat`` timings of ``n`` calls, after 5 warm-up calls [calls/s]."""
    for _ in range(5):
        fn()
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, time.perf_counter() - t0)
    return n / best


def worker(sizes: list[tuple[int, int]], rigs: list[int], n_frames: int) -> list[dict[str, Any]]:
    """Measure in this process (``MUJOCO_GL`` must already be set)."""
    import numpy as np

    from hydromj import config
    from hydromj.reference import sine
    from hydromj.render import FORCE_SCALE_N, RigRenderer, VideoRecorder, _Overlay, force_colour
    from hydromj.runner import PeriodRecord, Phase
    from hydromj.simulator import RigSimulator

    rig = config.rig_description(config.compose(["task=sine"]))
    dt, n_steps = 1e-3, 1500
    x_ref = sine(np.arange(n_steps) * dt, amplitude=0.2, frequency_hz=0.25, offsets=list(rig.home))
    rows = []
    for n_rigs in rigs:
        sim = RigSimulator(rig, n_rigs, timestep=dt)
        sim.reset(rig.initial_qpos(x_ref[0]))
        ref = np.ascontiguousarray(np.broadcast_to(rig.kinematics.to_cylinder(x_ref)[:, None, :], (n_steps, n_rigs, 2)))
        force, _, _ = sim.step(ref)
        force = force[..., 0]
        for width, height in sizes:
            row: dict[str, Any] = {"rigs": n_rigs, "width": width, "height": height}
            for key, overlay in (("frame_fps", True), ("no_overlay_fps", False)):
                with RigRenderer(sim.model, sim.data, width=width, height=height, overlay=overlay) as r:
                    row[key] = _fps(lambda: r.frame(force_N=float(force[-1, 0]), time_s=sim.time), n_frames)
            # The overlay alone (the difference of the two columns is below their noise).
            overlay = _Overlay(width, height)
            image = np.zeros((height, width, 3), dtype=np.uint8)
            colour = force_colour(-12.3)
            row["overlay_us"] = 1e6 / _fps(lambda: overlay.draw(image, -12.3, 1.234, colour, FORCE_SCALE_N), 1000)
            if n_rigs == 1 and width % 2 == 0 and height % 2 == 0:
                row["video_fps"] = _video_fps(sim, width, height, n_frames, PeriodRecord, Phase, VideoRecorder)
            rows.append(row)
    return rows


def _video_fps(sim, width, height, n_frames, PeriodRecord, Phase, VideoRecorder) -> float:
    import numpy as np

    phase = Phase("baseline", 0.0, 1.0, corrections=False, updates=False)
    t = np.arange(10) * sim.timestep
    record = PeriodRecord(
        t=t,
        phase=phase,
        force=np.full((10, sim.n_rigs, 2), -10.0),
        springs=np.full((10, sim.n_rigs, 1), -10.0),
        position=np.broadcast_to(sim.rig.kinematics.to_task(sim.hydraulics.strokes(sim.data)), (10, sim.n_rigs, 2)),
        reference=np.zeros((10, 2)),
        correction=np.zeros((sim.n_rigs, 2)),
        agent={},
        qpos=sim.rig_qpos(),
    )
    with tempfile.TemporaryDirectory() as tmp:
        # fps = 1 / period: a frame every period.
        rec = VideoRecorder(sim.model, sim.data, Path(tmp) / "bench.mp4", fps=100.0, width=width, height=height)
        rec.on_period(record)  # opens the writer (ffmpeg start-up is not per frame)
        t0 = time.perf_counter()
        for _ in range(n_frames):
            rec.on_period(record)
        rec.close()
        return n_frames / (time.perf_counter() - t0)


def _size(text: str) -> tuple[int, int]:
    w, _, h = text.lower().partition("x")
    return int(w), int(h)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--sizes", type=_size, nargs="+", default=[(320, 240), (640, 480)], help="WxH (default: 320x240 640x480)"
    )
    parser.add_argument("--rigs", type=int, nargs="+", default=[1, 100], help="batch sizes B (default: 1 100)")
    parser.add_argument("--frames", type=int, default=100, help="timed frames per measurement (default: 100)")
    parser.add_argument("--backends", nargs="+", default=list(glbackend.BACKENDS), help="default: egl osmesa")
    parser.add_argument("--json", type=Path, default=None, metavar="PATH", help="also write the numbers as JSON")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.worker:
        print(json.dumps(worker(args.sizes, args.rigs, args.frames)))
        return 0

    results: dict[str, Any] = {"machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"}
    print(f"RigRenderer frame rates; {results['machine']}; {args.frames} frames per number")
    for backend in args.backends:
        reason = glbackend.probe_gl_backend(backend)
        if reason is not None:
            print(f"{backend}: not available ({reason})")
            results[backend] = {"error": reason}
            continue
        cmd = [sys.executable, __file__, "--worker", "--frames", str(args.frames), "--rigs", *map(str, args.rigs)]
        cmd += ["--sizes", *(f"{w}x{h}" for w, h in args.sizes)]
        proc = subprocess.run(cmd, env=dict(os.environ, MUJOCO_GL=backend), capture_output=True, text=True)
        if proc.returncode != 0:
            print(f"{backend}: worker failed:\n{proc.stderr[-2000:]}")
            results[backend] = {"error": proc.stderr[-2000:]}
            continue
        results[backend] = json.loads(proc.stdout.strip().splitlines()[-1])

    head = (
        f"{'backend':>8} {'size':>9} {'B':>4} {'frame() fps':>12} {'no overlay fps':>15} {'overlay us':>11} "
        f"{'video fps':>10}"
    )
    print()
    print(head)
    print("-" * len(head))
    for backend in args.backends:
        rows = results.get(backend)
        if not isinstance(rows, list):
            continue
        for r in rows:
            video = f"{r['video_fps']:10.1f}" if "video_fps" in r else f"{'-':>10}"
            print(
                f"{backend:>8} {str(r['width']) + 'x' + str(r['height']):>9} {r['rigs']:>4} {r['frame_fps']:>12.1f} "
                f"{r['no_overlay_fps']:>15.1f} {r['overlay_us']:>11.1f} {video}"
            )
    print()
    print("frame() = colour + mjv_updateScene + mjr_render + read-back + overlay; video = VideoRecorder incl. H.264")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
