"""``render_mode="rgb_array"`` for the environments: frames of rig 0 with the force shown."""

from __future__ import annotations

from typing import Any

import numpy as np


def render_frame(renderer: Any, core: Any, width: int = 640, height: int = 480) -> tuple[Any, np.ndarray]:
    """Render the core's rig; creates the renderer on first use (MUJOCO_GL is the caller's choice)."""
    from hydromj.render import RigRenderer

    sim = core.episode.sim
    if renderer is None:
        renderer = RigRenderer(sim.model, sim.data, width=width, height=height)
    force = float(core.episode.instant.force[0, 0])
    time_s = core.episode.period * core.episode.n_sub * core.episode.dt
    return renderer, renderer.frame(force_N=force, time_s=time_s)
