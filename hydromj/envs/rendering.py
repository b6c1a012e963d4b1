"""``render_mode="rgb_array"`` for the environments: frames of rig 0 with the force shown."""

from __future__ import annotations

from typing import Any

import numpy as np


def render_frame(renderer: Any, core: Any, width: int = 640, height: int = 480) -> tuple[Any, np.ndarray]:
    """Render the core's rig; creates the renderer on first use (MUJOCO_GL is the caller's choice)."""
    from hydromj.render import RigRenderer  # start-up: MuJoCo's renderer only with render=true

    sim = core.episode.sim
    if renderer is None:
        renderer = RigRenderer(sim.model, sim.data, width=width, height=height)
    force = float(core.episode.instant.force[0, 0])
    time_s = core.episode.period * core.episode.n_sub * core.episode.dt
    return renderer, renderer.frame(force_N=force, time_s=time_s, spring_forces_N=renderer.spring_forces())


class RenderMixin:
    """``render()``/``close()`` of an environment holding ``self.core`` and ``self.render_mode``."""

    core: Any  # the environment's RigCore, set by the class this is mixed into
    render_mode: str | None = None
    _renderer: Any = None

    def render(self) -> np.ndarray | None:
        """An ``(H, W, 3)`` frame of the rig with ``render_mode="rgb_array"``, else None."""
        if self.render_mode != "rgb_array":
            return None
        self._renderer, frame = render_frame(self._renderer, self.core)
        return frame

    def close(self) -> None:
        """Release the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
