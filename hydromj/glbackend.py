"""Pick MuJoCo's off-screen OpenGL backend (``MUJOCO_GL``) for an entry point.

MuJoCo chooses its OpenGL backend once, when ``mujoco`` is imported, from the
``MUJOCO_GL`` environment variable (unset: GLFW, which needs a display). So a
script that renders must decide *before* it imports ``mujoco`` or any hydromj
module that does (``hydromj.render``, ``hydromj.simulator``, ``hydromj.runner``,
...)::

    from hydromj.glbackend import select_gl_backend
    select_gl_backend()            # sets MUJOCO_GL=egl or osmesa, or raises
    from hydromj.render import RigRenderer

This module imports no MuJoCo itself: each backend is tried in a subprocess.
Library code never calls :func:`select_gl_backend` (it sets a process-wide
environment variable); entry points, tests and benchmarks do.
"""

from __future__ import annotations

import os
import subprocess
import sys

BACKENDS: tuple[str, ...] = ("egl", "osmesa")
"""Off-screen backends tried, in this order by default."""

APT_PACKAGES: dict[str, str] = {
    "egl": "libegl1 libopengl0 libgl1-mesa-dri",
    "osmesa": "libosmesa6",
}
"""Debian/Ubuntu packages each backend needs (Mesa's software renderer, no GPU needed)."""

_PROBE = (
    "import mujoco\nr = mujoco.Renderer(mujoco.MjModel.from_xml_string('<mujoco/>'), 8, 8)\nr.render()\nr.close()\n"
)

# MuJoCo has chosen its backend once this module is loaded (``import mujoco`` does it).
_MUJOCO_GL_MODULE = "mujoco.rendering.classic.gl_context"


def probe_gl_backend(backend: str, *, timeout_s: float = 60.0) -> str | None:
    """Try to render an 8x8 image with ``MUJOCO_GL=backend`` in a fresh Python process.

    Args:
      backend: a ``MUJOCO_GL`` value (``egl``, ``osmesa``, ...).
      timeout_s: give up after this long [s].

    Returns:
      None if it works, else a one-line reason.
    """
    env = dict(os.environ, MUJOCO_GL=backend)
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=timeout_s
        )
    except subprocess.TimeoutExpired:
        return f"timed out after {timeout_s:g} s"
    if proc.returncode == 0:
        return None
    lines = [line.strip() for line in proc.stderr.splitlines() if line.strip()]
    return lines[-1] if lines else f"exit status {proc.returncode}"


def select_gl_backend(preferred: str | None = None) -> str:
    """Set ``MUJOCO_GL`` to an off-screen backend that works here; for entry points only.

    Must run before ``mujoco`` is imported in this process. If ``MUJOCO_GL`` is
    already set it is respected as it is (not tested). Otherwise ``preferred``
    (if given), then EGL, then OSMesa are each tried in a subprocess, and the
    first that renders is put into ``os.environ["MUJOCO_GL"]``.

    Args:
      preferred: backend to try first (``"egl"`` or ``"osmesa"``).

    Returns:
      The backend in force (the value of ``MUJOCO_GL``).

    Raises:
      ValueError: ``preferred`` is not one of :data:`BACKENDS`.
      RuntimeError: ``mujoco`` was imported already without ``MUJOCO_GL``, or
        no backend works (the message names each backend, why it failed and
        the apt packages it needs).
    """
    current = os.environ.get("MUJOCO_GL", "").strip()
    if current:
        return current
    if preferred is not None and preferred not in BACKENDS:
        raise ValueError(f"preferred={preferred!r}: allowed: {', '.join(BACKENDS)}")
    if _MUJOCO_GL_MODULE in sys.modules:
        raise RuntimeError(
            "select_gl_backend() must be called before mujoco is imported: "
            "mujoco was already imported without MUJOCO_GL and chose GLFW (needs a display)"
        )
    order = ([preferred] if preferred else []) + [b for b in BACKENDS if b != preferred]
    failures = []
    for backend in order:
        reason = probe_gl_backend(backend)
        if reason is None:
            os.environ["MUJOCO_GL"] = backend
            return backend
        failures.append(f"MUJOCO_GL={backend} failed ({reason})")
    packages = "; ".join(f"{b}: apt-get install {APT_PACKAGES[b]}" for b in BACKENDS)
    raise RuntimeError(f"no off-screen OpenGL backend works: {', '.join(failures)}; install one ({packages})")
