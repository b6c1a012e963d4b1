"""run.png's helper process: the same figure whether the helper draws it or this process does."""

from __future__ import annotations

import numpy as np

from hydromj import plotting

PNG = b"\x89PNG\r\n\x1a\n"


def _trace(n: int = 50) -> dict[str, np.ndarray]:
    t = np.arange(n) * 1e-3
    wave = np.sin(2 * np.pi * t)[:, None, None] * np.ones((1, 1, 2))
    return {
        "t": t,
        "springs": wave[..., :1],
        "force": wave,
        "reference": wave,
        "position": 0.9 * wave,
        "correction": 0.1 * wave,
        "tracking_error": 0.1 * wave,
    }


def test_helper_draws_the_same_png_as_this_process(tmp_path):
    args = (_trace(), [("baseline", 0.0, 0.02), ("learning", 0.02, 0.05)])
    plotting.plot_run(*args, tmp_path / "here.png", "a trial")
    with plotting.PlotProcess() as plotter:
        helper_pid = plotter._proc.pid
        plotter.plot_run(*args, tmp_path / "helper.png", "a trial")
        assert plotter._proc is None  # used once
    assert helper_pid > 0
    assert (tmp_path / "helper.png").read_bytes()[:8] == PNG
    assert (tmp_path / "helper.png").read_bytes() == (tmp_path / "here.png").read_bytes()


def test_a_dead_helper_falls_back_to_drawing_here(tmp_path):
    with plotting.PlotProcess() as plotter:
        plotter._proc.kill()
        plotter._proc.wait()
        plotter.plot_run(_trace(), [("baseline", 0.0, 0.05)], tmp_path / "run.png", "a trial")
    assert (tmp_path / "run.png").read_bytes()[:8] == PNG


def test_an_unused_helper_is_stopped():
    plotter = plotting.PlotProcess()
    proc = plotter._proc
    plotter.close()
    assert proc.poll() is not None
