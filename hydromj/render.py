"""Off-screen pictures and videos of one rig: MuJoCo's renderer plus a load-cell overlay.

Rendering needs an OpenGL backend chosen before ``mujoco`` is imported: entry
points call :func:`hydromj.glbackend.select_gl_backend` first (this module
never sets ``MUJOCO_GL`` itself).

:class:`RigRenderer` draws rig ``rig`` of a (batched) model from an
``MjData``; the other rigs of the batch are hidden, so a frame costs the same
for B = 1 and B = 500. Each spring of the object (the spatial tendons
``spring<j>`` between rod ends) is coloured by its own force: grey at F = 0,
blue in compression (F < 0), red in tension (F > 0), saturated at
``force_scale_N``. The overlay (top left) prints a force [N] (ram 1's load
cell) and the time [s] and shows the force as a bar (left: compression,
right: tension).

:class:`VideoRecorder` is a run-loop observer (``on_period(record)``) that
renders every k-th control period of one trial into an MP4 (imageio-ffmpeg,
H.264).
"""

from __future__ import annotations

import copy
import os
import re
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from hydromj.rig import prefixed_qpos_addresses, rig_prefix

if TYPE_CHECKING:
    from imageio.core.format import Format

    from hydromj.records import PeriodRecord

FORCE_SCALE_N = 25.0
"""Default |F| [N] at which the object's colour saturates (the paper's baseline peak, Sec. 4.2)."""

_HIDDEN_GROUP = mujoco.mjNGROUP - 1  # visualisation group the other rigs are moved to
_NEUTRAL = np.array([0.82, 0.82, 0.80])
_COMPRESSION = np.array([0.10, 0.30, 1.00])
_TENSION = np.array([1.00, 0.15, 0.10])
_RIG_NAME = re.compile(r"rig(\d+)/")


def force_colour(force_N: float, scale_N: float = FORCE_SCALE_N) -> np.ndarray:
    """RGB in [0, 1] of the object at load-cell force ``force_N`` [N]: grey at 0 (and NaN), blue
    in compression, red in tension, saturated from ``|force_N| >= scale_N``."""
    if np.isnan(force_N):
        return _NEUTRAL.copy()
    s = min(abs(force_N) / scale_N, 1.0)
    target = _COMPRESSION if force_N < 0 else _TENSION
    return (1.0 - s) * _NEUTRAL + s * target


class RigRenderer:
    """Renders one rig of a model off-screen, with its load-cell force and time overlaid.

    The renderer keeps its own copy of ``model`` (only visual fields differ:
    other rigs hidden, the object's colour) and reads ``data`` without ever
    writing it, so rendering cannot change the physics. What it draws is the
    state of ``data``'s last kinematics pass: after ``mj_step`` that is the
    state at the start of the step (one physics step behind ``data.time``).

    Args:
      model: the simulator's MjModel (one rig, or a batch built by
        :func:`hydromj.rig.build_batched_model`).
      data: the MjData to draw (e.g. ``RigSimulator.data``).
      width: image width [px].
      height: image height [px].
      camera: camera name; ``"front"`` resolves to ``rig<rig>/front`` in a
        batched model (``"top"`` likewise). An exact name or an id also works.
      rig: which rig of the batch to draw (batch index).
      force_scale_N: |F| [N] at which the object's colour and the force bar
        saturate.
      overlay: draw the force and time panel.

    Raises:
      ValueError: unknown camera or rig.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        *,
        width: int = 640,
        height: int = 480,
        camera: str | int = "front",
        rig: int = 0,
        force_scale_N: float = FORCE_SCALE_N,
        overlay: bool = True,
    ) -> None:
        self._renderer: mujoco.Renderer | None = None
        if width < 1 or height < 1:
            raise ValueError(f"image size {width}x{height}: must be positive")
        self._model = copy.deepcopy(model)
        self._data = data
        self.width = width
        self.height = height
        self.rig = rig
        self.force_scale_N = float(force_scale_N)
        self.overlay = overlay
        batched = _is_batched(model)
        prefix = rig_prefix(rig) if batched else ""
        if batched and not any(
            (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or "").startswith(prefix) for j in range(model.njnt)
        ):
            raise ValueError(f"rig={rig}: the model has no rig of that index")
        if not batched and rig != 0:
            raise ValueError(f"rig={rig}: the model is a single unprefixed rig (only rig=0)")
        self.camera_id = _resolve_camera(model, camera, prefix)
        self._prefix = prefix
        self._springs = _spring_banks(model, prefix)  # [(visual tendon id, bank actuator ids)]
        if batched:
            _hide_other_rigs(self._model, rig)
        # The off-screen buffer must hold the image (rig.xml's offwidth/offheight are only defaults).
        vis = self._model.vis.global_
        vis.offwidth = max(int(vis.offwidth), width)
        vis.offheight = max(int(vis.offheight), height)
        self._option = mujoco.MjvOption()
        self._option.geomgroup[_HIDDEN_GROUP] = 0
        self._option.sitegroup[_HIDDEN_GROUP] = 0
        self._option.tendongroup[_HIDDEN_GROUP] = 0
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = self.camera_id
        self._overlay = _Overlay(width, height)
        self._renderer = mujoco.Renderer(self._model, height, width)

    @property
    def label_region(self) -> tuple[slice, slice]:
        """``(rows, cols)`` of the overlay panel in a frame (what the force and time change)."""
        return self._overlay.region

    def spring_forces(self) -> np.ndarray:
        """``(S,)`` each spring's force in ``data`` [N], tension positive (its banks' actuator forces)."""
        return np.array([sign * self._data.actuator_force[banks].sum() for _, banks, sign in self._springs])

    def load_cell_force(self) -> float:
        """The first spring's force in ``data`` [N] (for two rams: the object force; NaN without springs)."""
        forces = self.spring_forces()
        return float(forces[0]) if forces.size else float("nan")

    def frame(
        self, force_N: float | None = None, time_s: float | None = None, spring_forces_N: np.ndarray | None = None
    ) -> np.ndarray:
        """Render the current state.

        Args:
          force_N: force to print [N]; default the first spring's force in ``data``.
          time_s: time to show [s]; default ``data.time``.
          spring_forces_N: ``(S,)`` each spring's force [N] for its colour;
            default the forces in ``data`` (or ``force_N`` for all, if given).

        Returns:
          ``(height, width, 3)`` uint8 RGB image (a new array).
        """
        if self._renderer is None:
            raise RuntimeError("RigRenderer.frame() after close()")
        force = self.load_cell_force() if force_N is None else float(force_N)
        t = float(self._data.time) if time_s is None else float(time_s)
        colour = force_colour(force, self.force_scale_N)
        if spring_forces_N is None:
            spring_forces_N = self.spring_forces() if force_N is None else np.full(len(self._springs), force)
        for (tendon, _, _), spring_force in zip(self._springs, spring_forces_N):
            self._model.tendon_rgba[tendon, :3] = force_colour(float(spring_force), self.force_scale_N)
        self._renderer.update_scene(self._data, self._camera, self._option)
        image = self._renderer.render()
        if self.overlay:
            self._overlay.draw(image, force, t, colour, self.force_scale_N)
        return image

    def close(self) -> None:
        """Free the OpenGL context (call it: some backends complain if left to the garbage collector)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> RigRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class VideoRecorder:
    """Run-loop observer writing an MP4 of one trial (rig), one frame every k-th control period.

    ``k = round(playback_speed / (fps * period))`` (at least 1), from the first
    record's period; the file's frame rate is then set to
    ``playback_speed / (k * period)`` (attribute ``fps``) so that it plays at
    ``playback_speed`` times real time exactly. Each frame shows the state at
    the last sample of its period, with the measured load-cell force
    (``record.force``) of that sample.

    Two ways to get the geometry:

    * ``data`` given (e.g. ``RigSimulator.data`` of the running simulator):
      frames draw that data as it is after each period;
    * ``data=None``: the recorder poses its own MjData of ``model`` from each
      record's joint positions (``record.qpos``), so any model of the same rig
      will do (e.g. a one-rig ``RigSimulator(rig, 1, ...).model``), and it
      works with :func:`hydromj.runner.run`, which builds its simulator
      internally.

    Frames stream to ``<path stem>.partial.mp4`` beside ``path``, renamed to
    ``path`` by :meth:`close`; so ``path`` exists only once it is complete.
    Leaving a ``with`` block by an exception deletes the partial file instead.

    Example, with the run loop (an entry point has called
    :func:`hydromj.glbackend.select_gl_backend` before importing hydromj)::

        model = RigSimulator(config.rig_description(cfg), 1, timestep=cfg.sim.dt).model
        with VideoRecorder(model, None, stage / "video.mp4", fps=30) as video:
            result = run(cfg, observers=[video])

    Args:
      model: MjModel of the rig or batch (see above).
      data: MjData to draw, or None to pose from the records.
      path: MP4 to write; its folder must exist.
      fps: target frame rate of the video [1/s].
      playback_speed: video time per simulated time (1: real time, 0.25: 4x
        slow motion).
      width: frame width [px], even (H.264 with yuv420p).
      height: frame height [px], even.
      camera: as for :class:`RigRenderer`.
      rig: batch index of the trial to film.
      force_scale_N: as for :class:`RigRenderer`.
      quality: imageio-ffmpeg quality, 0 (worst) to 10 (best).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData | None,
        path: Path | str,
        *,
        fps: float = 30.0,
        playback_speed: float = 1.0,
        width: int = 640,
        height: int = 480,
        camera: str | int = "front",
        rig: int = 0,
        force_scale_N: float = FORCE_SCALE_N,
        quality: float = 7.0,
    ) -> None:
        if width % 2 or height % 2:
            raise ValueError(f"video size {width}x{height}: width and height must be even (H.264, yuv420p)")
        if not fps > 0 or not playback_speed > 0:
            raise ValueError(f"fps={fps}, playback_speed={playback_speed}: must be > 0")
        self.path = Path(path)
        self.target_fps = float(fps)
        self.playback_speed = float(playback_speed)
        self.quality = float(quality)
        self.rig = rig
        self._timestep = float(model.opt.timestep)
        self._posed = data is None
        if data is None:
            data = mujoco.MjData(model)
            self._qpos_adr = prefixed_qpos_addresses(model, rig_prefix(rig) if _is_batched(model) else "")
        self._data = data
        self._model = model
        self._renderer = RigRenderer(
            model, data, width=width, height=height, camera=camera, rig=rig, force_scale_N=force_scale_N
        )
        self._partial = self.path.with_name(self.path.stem + ".partial" + (self.path.suffix or ".mp4"))
        self._writer: Format.Writer | None = None
        self.every: int | None = None
        """k: a frame every this many control periods (set by the first record)."""
        self.fps: float | None = None
        """Frame rate written to the file [1/s] (set by the first record)."""
        self.frames_written = 0
        self._periods = 0
        self._closed = False

    def on_period(self, record: PeriodRecord) -> None:
        """Render this period's last sample if it is a k-th period."""
        if self._closed:
            raise RuntimeError("VideoRecorder.on_period() after close()")
        if self.every is None:
            period_s = len(record.t) * self._timestep
            self.every = max(1, round(self.playback_speed / (self.target_fps * period_s)))
            self.fps = self.playback_speed / (self.every * period_s)
        k = self._periods
        self._periods += 1
        if k % self.every:
            return
        if self._posed:
            self._data.qpos[self._qpos_adr] = record.qpos[self.rig]
            mujoco.mj_fwdPosition(self._model, self._data)
        image = self._renderer.frame(
            force_N=float(record.force[-1, self.rig, 0]),
            time_s=float(record.t[-1]),
            spring_forces_N=record.springs[-1, self.rig],
        )
        if self._writer is None:
            import imageio.v2 as imageio  # start-up: imageio only when a video is written

            self._writer = imageio.get_writer(
                self._partial,
                format="FFMPEG",
                mode="I",
                fps=self.fps,
                codec="libx264",
                quality=self.quality,
                pixelformat="yuv420p",
                macro_block_size=2,
                ffmpeg_log_level="error",
            )
        self._writer.append_data(image)
        self.frames_written += 1

    def close(self) -> Path | None:
        """Finish the MP4 and move it to ``path``; returns ``path`` (None if no frame was taken)."""
        if self._closed:
            return self.path if self.frames_written else None
        self._closed = True
        self._renderer.close()
        if self._writer is None:
            return None
        self._writer.close()
        os.replace(self._partial, self.path)
        return self.path

    def discard(self) -> None:
        """Stop and delete the partial video (e.g. after a failed run)."""
        if not self._closed:
            self._closed = True
            self._renderer.close()
            if self._writer is not None:
                self._writer.close()
                self._partial.unlink(missing_ok=True)

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.discard()


def _resolve_camera(model: mujoco.MjModel, camera: str | int, prefix: str) -> int:
    if isinstance(camera, (int, np.integer)):
        if not 0 <= camera < model.ncam:
            raise ValueError(f"camera={camera}: the model has cameras 0..{model.ncam - 1}")
        return int(camera)
    for name in (camera, prefix + camera):
        cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
        if cam >= 0:
            return cam
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
    shown = [n for n in names if n and n.startswith(prefix)] or names
    raise ValueError(f"camera={camera!r}: no such camera; allowed: {', '.join(map(str, shown))}")


def _is_batched(model: mujoco.MjModel) -> bool:
    """Whether ``model`` is a batch built by ``build_batched_model`` (its names carry ``rig<b>/``)."""
    return model.njnt > 0 and (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, 0) or "").startswith(rig_prefix(0))


def _spring_banks(model: mujoco.MjModel, prefix: str) -> list[tuple[int, np.ndarray, float]]:
    """Each spring's visual tendon ``spring<j>``, the actuators on its length tendon and the sign of their force.

    A ram rig's spring acts on a fixed tendon ``spring<j>_length`` whose actuator
    force is the tension; an arm rig's spring is the spatial tendon itself, whose
    actuator force pushes the halves apart (minus the tension).
    """
    out = []
    j = 1
    while (tendon := mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, f"{prefix}spring{j}")) >= 0:
        length = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, f"{prefix}spring{j}_length")
        sign = 1.0 if length >= 0 else -1.0
        target = length if length >= 0 else tendon
        banks = np.flatnonzero(
            (model.actuator_trntype == mujoco.mjtTrn.mjTRN_TENDON) & (model.actuator_trnid[:, 0] == target)
        )
        out.append((tendon, banks, sign))
        j += 1
    return out


def _hide_other_rigs(model: mujoco.MjModel, rig: int) -> None:
    """Move every geom, site and tendon of the other rigs to a hidden group and switch off their lights."""
    for kind, group in (
        (mujoco.mjtObj.mjOBJ_GEOM, model.geom_group),
        (mujoco.mjtObj.mjOBJ_SITE, model.site_group),
        (mujoco.mjtObj.mjOBJ_TENDON, model.tendon_group),
    ):
        for i in range(group.shape[0]):
            if _other_rig(mujoco.mj_id2name(model, kind, i), rig):
                group[i] = _HIDDEN_GROUP
    for i in range(model.nlight):
        if _other_rig(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_LIGHT, i), rig):
            model.light_active[i] = 0


def _other_rig(name: str | None, rig: int) -> bool:
    match = _RIG_NAME.match(name or "")
    return match is not None and int(match.group(1)) != rig


# ---------------------------------------------------------------- overlay text

# 5x7 bitmap glyphs, rows top to bottom ("#" = ink).
_GLYPH_ROWS = {
    " ": "..... ..... ..... ..... ..... ..... .....",
    "0": ".###. #...# #..## #.#.# ##..# #...# .###.",
    "1": "..#.. .##.. ..#.. ..#.. ..#.. ..#.. .###.",
    "2": ".###. #...# ....# ...#. ..#.. .#... #####",
    "3": "##### ...#. ..#.. ...#. ....# #...# .###.",
    "4": "...#. ..##. .#.#. #..#. ##### ...#. ...#.",
    "5": "##### #.... ####. ....# ....# #...# .###.",
    "6": "..##. .#... #.... ####. #...# #...# .###.",
    "7": "##### ....# ...#. ..#.. .#... .#... .#...",
    "8": ".###. #...# #...# .###. #...# #...# .###.",
    "9": ".###. #...# #...# .#### ....# ...#. .##..",
    "+": "..... ..#.. ..#.. ##### ..#.. ..#.. .....",
    "-": "..... ..... ..... ##### ..... ..... .....",
    ".": "..... ..... ..... ..... ..... .##.. .##..",
    ",": "..... ..... ..... ..... .##.. ..#.. .#...",
    ":": "..... .##.. .##.. ..... .##.. .##.. .....",
    "=": "..... ..... ##### ..... ##### ..... .....",
    "(": "...#. ..#.. .#... .#... .#... ..#.. ...#.",
    ")": ".#... ..#.. ...#. ...#. ...#. ..#.. .#...",
    "/": "..... ....# ...#. ..#.. .#... #.... .....",
    "%": "##... ##..# ...#. ..#.. .#... #..## ...##",
    "?": ".###. #...# ....# ...#. ..#.. ..... ..#..",
    "A": ".###. #...# #...# ##### #...# #...# #...#",
    "B": "####. #...# #...# ####. #...# #...# ####.",
    "C": ".###. #...# #.... #.... #.... #...# .###.",
    "D": "###.. #..#. #...# #...# #...# #..#. ###..",
    "E": "##### #.... #.... ####. #.... #.... #####",
    "F": "##### #.... #.... ####. #.... #.... #....",
    "G": ".###. #...# #.... #.### #...# #...# .####",
    "H": "#...# #...# #...# ##### #...# #...# #...#",
    "I": ".###. ..#.. ..#.. ..#.. ..#.. ..#.. .###.",
    "J": "..### ...#. ...#. ...#. ...#. #..#. .##..",
    "K": "#...# #..#. #.#.. ##... #.#.. #..#. #...#",
    "L": "#.... #.... #.... #.... #.... #.... #####",
    "M": "#...# ##.## #.#.# #.#.# #...# #...# #...#",
    "N": "#...# #...# ##..# #.#.# #..## #...# #...#",
    "O": ".###. #...# #...# #...# #...# #...# .###.",
    "P": "####. #...# #...# ####. #.... #.... #....",
    "Q": ".###. #...# #...# #...# #.#.# #..#. .##.#",
    "R": "####. #...# #...# ####. #.#.. #..#. #...#",
    "S": ".#### #.... #.... .###. ....# ....# ####.",
    "T": "##### ..#.. ..#.. ..#.. ..#.. ..#.. ..#..",
    "U": "#...# #...# #...# #...# #...# #...# .###.",
    "V": "#...# #...# #...# #...# #...# .#.#. ..#..",
    "W": "#...# #...# #...# #.#.# #.#.# #.#.# .#.#.",
    "X": "#...# #...# .#.#. ..#.. .#.#. #...# #...#",
    "Y": "#...# #...# .#.#. ..#.. ..#.. ..#.. ..#..",
    "Z": "##### ....# ...#. ..#.. .#... #.... #####",
    "a": "..... ..... .###. ....# .#### #...# .####",
    "b": "#.... #.... #.##. ##..# #...# #...# ####.",
    "c": "..... ..... .###. #.... #.... #...# .###.",
    "d": "....# ....# .##.# #..## #...# #...# .####",
    "e": "..... ..... .###. #...# ##### #.... .###.",
    "f": "..##. .#..# .#... ###.. .#... .#... .#...",
    "g": "..... .#### #...# #...# .#### ....# .###.",
    "h": "#.... #.... #.##. ##..# #...# #...# #...#",
    "i": "..#.. ..... .##.. ..#.. ..#.. ..#.. .###.",
    "j": "...#. ..... ..##. ...#. ...#. #..#. .##..",
    "k": "#.... #.... #..#. #.#.. ##... #.#.. #..#.",
    "l": ".##.. ..#.. ..#.. ..#.. ..#.. ..#.. .###.",
    "m": "..... ..... ##.#. #.#.# #.#.# #...# #...#",
    "n": "..... ..... #.##. ##..# #...# #...# #...#",
    "o": "..... ..... .###. #...# #...# #...# .###.",
    "p": "..... ..... ####. #...# ####. #.... #....",
    "q": "..... ..... .##.# #..## .#### ....# ....#",
    "r": "..... ..... #.##. ##..# #.... #.... #....",
    "s": "..... ..... .###. #.... .###. ....# ####.",
    "t": ".#... .#... ###.. .#... .#... .#..# ..##.",
    "u": "..... ..... #...# #...# #...# #..## .##.#",
    "v": "..... ..... #...# #...# #...# .#.#. ..#..",
    "w": "..... ..... #...# #...# #.#.# #.#.# .#.#.",
    "x": "..... ..... #...# .#.#. ..#.. .#.#. #...#",
    "y": "..... ..... #...# #...# .#### ....# .###.",
    "z": "..... ..... ##### ...#. ..#.. .#... #####",
}
_GLYPH_H, _GLYPH_W, _ADVANCE = 7, 5, 6  # [font px]; one blank column between glyphs
_GLYPHS = {
    ch: np.array([[c == "#" for c in row] + [False] for row in rows.split()], dtype=bool)
    for ch, rows in _GLYPH_ROWS.items()
}


def text_mask(text: str, scale: int = 1) -> np.ndarray:
    """Ink of ``text`` in the built-in 5x7 font: ``(7 scale, 6 scale len(text))`` bool (unknown characters: ``?``)."""
    cells = [_GLYPHS.get(ch, _GLYPHS["?"]) for ch in text] or [_GLYPHS[" "]]
    mask = np.concatenate(cells, axis=1)
    return np.repeat(np.repeat(mask, scale, axis=0), scale, axis=1)


class _Overlay:
    """Top-left panel: force and time lines and a force bar, drawn in place on a frame."""

    _LINE_CHARS = 12  # "F   -24.48 N", "t    1.234 s"

    def __init__(self, width: int, height: int) -> None:
        self.scale = s = max(1, height // 180)
        pad = 3 * s
        self._line_h = (_GLYPH_H + 3) * s
        text_w = self._LINE_CHARS * _ADVANCE * s
        self._bar_h = 4 * s
        panel_h = pad + 2 * self._line_h + self._bar_h + pad
        panel_w = pad + text_w + pad
        y0 = x0 = 2 * s
        y1, x1 = min(height, y0 + panel_h), min(width, x0 + panel_w)
        self.region = (slice(y0, y1), slice(x0, x1))
        self._origin = (y0 + pad, x0 + pad)
        self._text_w = text_w

    def draw(self, image: np.ndarray, force_N: float, time_s: float, colour: np.ndarray, scale_N: float) -> None:
        rows, cols = self.region
        panel = image[rows, cols]
        panel[...] = (panel * 0.3).astype(np.uint8)  # darken for contrast
        y, x = self._origin
        lines = (f"F {force_N:+8.2f} N", f"t {time_s:8.3f} s")
        for i, line in enumerate(lines):
            self._blit(image, text_mask(line[: self._LINE_CHARS], self.scale), y + i * self._line_h, x, (255, 255, 255))
        # Force bar: centre = 0 N, half width = scale_N.
        by = y + 2 * self._line_h
        half = self._text_w // 2
        centre = x + half
        frac = max(-1.0, min(1.0, force_N / scale_N)) if np.isfinite(force_N) else 0.0
        reach = int(round(frac * half))
        lo, hi = sorted((centre, centre + reach))
        bar = image[by : by + self._bar_h]
        bar[:, x : x + self._text_w] = 70
        bar[:, lo : hi + 1] = (np.asarray(colour) * 255).astype(np.uint8)
        bar[:, centre : centre + max(1, self.scale // 2)] = 255

    @staticmethod
    def _blit(image: np.ndarray, mask: np.ndarray, y: int, x: int, rgb: tuple[int, int, int]) -> None:
        h = min(mask.shape[0], image.shape[0] - y)
        w = min(mask.shape[1], image.shape[1] - x)
        if h > 0 and w > 0:
            image[y : y + h, x : x + w][mask[:h, :w]] = rgb
