"""B rigs stepped together: MuJoCo rigid bodies + the hydraulic cylinders of each rig.

One physics step, for every cylinder of every rig (``hydromj.hydraulics.cylinder``):

1. ``mj_step1``: MuJoCo's position and velocity stages; each cylinder's stroke
   y and velocity v are its actuator's length (less its offset) and velocity;
2. the spool and chamber states advance over the step by RK4 with y, v and the
   P-control command u = K_p (y_ref - y_measured) held (saturated at the
   amplifier's +/- max_command);
3. the end-of-step cylinder force A_1 P_1 - A_2 P_2 goes into its actuator;
4. ``mj_step2``: MuJoCo integrates the rigid bodies and the object's springs,
   and the load cells and spring forces (``ForceProbe``) are sampled from the
   actuator forces at the start of the step.

The whole loop over a control period runs in one numba function (no Python per
step, no Python per cylinder); B = 1 is the same code path.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np

from hydromj.errors import ConfigError
from hydromj.hydraulics.cylinder import DIVERGED_FORCE_N, HydraulicCylinders, SimulationDiverged
from hydromj.rig import RigDescription, build_batched_model, rig_prefix, rig_qpos_addresses

__all__ = ["DIVERGED_FORCE_N", "RigSimulator", "SimulationDiverged"]


class RigSimulator:
    """B independent copies of one rig in one MjModel, with their hydraulics.

    Args:
      rig: the rig (its MjSpec, cylinders, load cells and springs).
      n_rigs: B.
      timestep: physics step [s].

    Attributes:
      model, data: the batched MuJoCo model and its data.
      hydraulics: the ``(B, N)`` cylinders.
      qpos_adr: ``(B, nq)`` where each rig's qpos lives in ``data.qpos``.
    """

    def __init__(self, rig: RigDescription, n_rigs: int, *, timestep: float) -> None:
        spec = rig.spec.copy()
        spec.option.timestep = timestep
        self.rig = rig
        self.model = build_batched_model(spec, n_rigs)
        self.data = mujoco.MjData(self.model)
        self.hydraulics = HydraulicCylinders(
            self.model,
            rig.cylinders,
            prefixes=[rig_prefix(b) for b in range(n_rigs)],
            probes=rig.load_cells + rig.springs,
            supply=rig.supply,
        )
        self.qpos_adr = rig_qpos_addresses(self.model, n_rigs)
        self.n_rigs = n_rigs
        self.n_rams = rig.n_rams
        self.n_cells = len(rig.load_cells)
        self.timestep = timestep
        self.time = 0.0
        self._warnings: np.ndarray | None = None  # set by reset()

    @property
    def states(self) -> np.ndarray:
        """``(B, N, 4)`` valve and chamber states (P1 [Pa], P2 [Pa], x_v [m], dx_v/dt [m/s])."""
        return self.hydraulics.states

    @property
    def params(self) -> np.ndarray:
        """``(B, N, P)`` packed cylinder parameters."""
        return self.hydraulics.params

    def reset(self, qpos: np.ndarray) -> None:
        """Put every rig at rest at ``qpos`` (one rig's joint positions, ``(nq,)`` or ``(B, nq)``).

        Spools closed, each cylinder's chambers at static balance with its load
        (``HydraulicCylinders.reset``), P_1 + P_2 = P_s + P_r.
        """
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.qpos_adr] = np.broadcast_to(qpos, self.qpos_adr.shape)
        self.hydraulics.reset(self.data)
        self.time = 0.0
        self._warning_counts = self.data.warning.number  # a view of MjData's counters
        self._warnings = self._warning_counts.copy()

    def rig_qpos(self) -> np.ndarray:
        """``(B, nq)`` each rig's joint positions now."""
        return self.data.qpos[self.qpos_adr]

    def parameters(self) -> np.ndarray:
        """``(B, N, P)`` the packed cylinder parameter rows in use (``servo``'s indices)."""
        return self.hydraulics.params

    def supply_setting(self) -> np.ndarray:
        """``(B,)`` each rig's pump setting [Pa]."""
        return self.hydraulics.supply_setting

    def set_parameters(self, params: np.ndarray, supply_setting: np.ndarray) -> None:
        """Use these parameter rows ``(B, N, P)`` and pump settings ``(B,)`` from the next step (faults)."""
        self.hydraulics.params[:] = params
        self.hydraulics.supply_setting[:] = supply_setting

    def stop_spools(self, mask: np.ndarray) -> None:
        """Zero the spool velocity of the cylinders in ``mask`` ``(B, N)`` (a spool that sticks)."""
        from hydromj.hydraulics import servo  # start-up: the compiled valve model only when its indices are needed

        self.hydraulics.states[..., servo.VV][mask] = 0.0

    def step(
        self,
        stroke_references: np.ndarray,
        *,
        encoder_offset: np.ndarray | None = None,
        encoder_resolution: float = 0.0,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance ``n`` physics steps.

        Args:
          stroke_references: ``(n, B, N)`` cylinder stroke references [m], one per physics step.
          encoder_offset: ``(B, N)`` error of each position reading [m] that the
            P loops act on (default none); see ``hydromj.sensors``.
          encoder_resolution: quantisation of the readings [m] (0: exact).

        Returns:
          ``(load_cells, strokes, springs)``: ``(n, B, N)`` each ram's load cell
          [N] (before any filter), ``(n, B, N)`` strokes [m] and ``(n, B, S)``
          spring forces [N], all sampled at the start of each step.

        Raises:
          SimulationDiverged: a state became non-finite (names time and rig).
        """
        if self._warnings is None:
            raise RuntimeError("RigSimulator.step() before reset()")
        t0 = self.time
        try:
            stroke, probes = self.hydraulics.step(
                self.data, stroke_references, encoder_offset=encoder_offset, encoder_resolution=encoder_resolution
            )
        except SimulationDiverged as exc:  # it names the cylinder, rig and time (data.time is self.time)
            assert exc.step is not None  # the cylinders' step always names the step
            self.time = t0 + exc.step * self.timestep
            raise
        self.time = t0 + stroke.shape[0] * self.timestep
        self._check_warnings(t0)
        return probes[..., : self.n_cells], stroke, probes[..., self.n_cells :]

    def _check_warnings(self, t0: float) -> None:
        """Raise if MuJoCo warned during the steps (the compiled loop checks every probe's finiteness)."""
        warned = self._warning_counts != self._warnings
        if warned.any():
            names = ", ".join(mujoco.mjtWarning(i).name for i in np.flatnonzero(warned))
            raise SimulationDiverged(f"MuJoCo warned {names} between t={t0:.3f} and {self.time:.3f} s")


class _ShardedHydraulics:
    """The hydraulic read-outs of a :class:`ShardedSimulator`, joined along the batch."""

    def __init__(self, shards: list[RigSimulator]) -> None:
        self._shards = shards

    def pressures(self) -> np.ndarray:
        """``(B, N, 2)`` chamber pressures [Pa]."""
        return np.concatenate([s.hydraulics.pressures() for s in self._shards])

    @property
    def pressure_clips(self) -> np.ndarray:
        """``(B,)`` chamber-steps clipped at the cavitation floor so far."""
        return np.concatenate([s.hydraulics.pressure_clips for s in self._shards])

    @property
    def supply_pressure(self) -> np.ndarray:
        """``(B,)`` each rig's supply pressure [Pa]."""
        return np.concatenate([s.hydraulics.supply_pressure for s in self._shards])

    @property
    def states(self) -> np.ndarray:
        """``(B, N, 4)`` valve and chamber states."""
        return np.concatenate([s.hydraulics.states for s in self._shards])


class ShardedSimulator:
    """B rigs as ``shards`` :class:`RigSimulator` of about B / shards rigs each, stepped in parallel threads.

    The compiled loop holds no interpreter lock, so the shards' physics runs on
    as many cores as there are shards. Each rig's arithmetic is that of a
    single :class:`RigSimulator` (the rigs of a batched model are
    independent), so results equal the unsharded ones. Same interface as
    :class:`RigSimulator` for what :class:`hydromj.runner.Episode` uses;
    ``model`` and ``data`` are the first shard's (rig 0 is its rig 0).
    """

    def __init__(self, rig: RigDescription, n_rigs: int, *, timestep: float, shards: int) -> None:
        from concurrent.futures import ThreadPoolExecutor  # start-up: only for a sharded batch

        shards = max(1, min(int(shards), n_rigs))
        sizes = [len(part) for part in np.array_split(np.arange(n_rigs), shards)]
        self._shards = [RigSimulator(rig, size, timestep=timestep) for size in sizes]
        self._bounds = np.cumsum([0, *sizes])
        self._pool = ThreadPoolExecutor(max_workers=shards, thread_name_prefix="hydromj-shard")
        self.hydraulics = _ShardedHydraulics(self._shards)
        self.rig, self.n_rigs, self.n_rams, self.timestep = rig, n_rigs, rig.n_rams, timestep
        self.model, self.data = self._shards[0].model, self._shards[0].data

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self._shards[0].time

    def reset(self, qpos: np.ndarray) -> None:
        """As :meth:`RigSimulator.reset` (``qpos`` ``(nq,)`` or ``(B, nq)``)."""
        q = np.asarray(qpos)
        for k, shard in enumerate(self._shards):
            shard.reset(q if q.ndim == 1 else q[self._bounds[k] : self._bounds[k + 1]])

    def rig_qpos(self) -> np.ndarray:
        """``(B, nq)`` each rig's joint positions now."""
        return np.concatenate([s.rig_qpos() for s in self._shards])

    def _parts(self):
        return [(shard, slice(self._bounds[k], self._bounds[k + 1])) for k, shard in enumerate(self._shards)]

    def parameters(self) -> np.ndarray:
        """``(B, N, P)`` the packed cylinder parameter rows in use (a copy)."""
        return np.concatenate([s.parameters() for s in self._shards])

    def supply_setting(self) -> np.ndarray:
        """``(B,)`` each rig's pump setting [Pa] (a copy)."""
        return np.concatenate([s.supply_setting() for s in self._shards])

    def set_parameters(self, params: np.ndarray, supply_setting: np.ndarray) -> None:
        """As :meth:`RigSimulator.set_parameters`."""
        for shard, rows in self._parts():
            shard.set_parameters(params[rows], supply_setting[rows])

    def stop_spools(self, mask: np.ndarray) -> None:
        """As :meth:`RigSimulator.stop_spools`."""
        for shard, rows in self._parts():
            shard.stop_spools(mask[rows])

    def step(
        self,
        stroke_references: np.ndarray,
        *,
        encoder_offset: np.ndarray | None = None,
        encoder_resolution: float = 0.0,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """As :meth:`RigSimulator.step`, the shards in parallel."""
        offset = None if encoder_offset is None else np.broadcast_to(encoder_offset, (self.n_rigs, self.n_rams))

        def run(k: int):
            lo, hi = self._bounds[k], self._bounds[k + 1]
            return self._shards[k].step(
                stroke_references[:, lo:hi],
                encoder_resolution=encoder_resolution,
                encoder_offset=None if offset is None else offset[lo:hi],
            )

        parts = list(self._pool.map(run, range(len(self._shards))))
        cells, strokes, springs = (np.concatenate([p[i] for p in parts], axis=1) for i in range(3))
        return cells, strokes, springs


MAX_BATCH_RIGS = 5000
"""Most rigs one run batches into one model (about 0.7 s to build 1000 copies of the paper rig)."""


def check_batch(rig: RigDescription, n_rigs: int, key: str = "trials") -> None:
    """Raise :class:`~hydromj.errors.ConfigError` (one line naming ``key``) if ``n_rigs`` rigs cannot be
    batched in one model here.

    The memory of a batch is estimated from a two-rig model (MuJoCo's model
    and data buffers and arena per rig) against the memory available now.
    """

    if n_rigs <= 64:
        return
    spec = rig.spec.copy()
    one = build_batched_model(spec, 1)
    two = build_batched_model(rig.spec.copy(), 2)
    per_rig = (
        two.nbuffer + two.narena + mujoco.MjData(two).nbuffer - one.nbuffer - one.narena - mujoco.MjData(one).nbuffer
    )
    per_rig = max(per_rig, 1) + 4096  # the hydraulic states, probes and metrics of a rig
    need = per_rig * n_rigs
    try:
        available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        available = None
    advice = "run it as a study (python -m hydromj.study), which batches trials in blocks"
    if n_rigs > MAX_BATCH_RIGS:
        raise ConfigError(
            f"{key}={n_rigs}: at most {MAX_BATCH_RIGS} rigs in one run (about {need / 2**30:.1f} GiB); {advice}"
        )
    if available is not None and need > 0.5 * available:
        raise ConfigError(
            f"{key}={n_rigs}: needs about {need / 2**30:.1f} GiB ({per_rig / 2**10:.0f} KiB per rig), "
            f"{available / 2**30:.1f} GiB available; {advice}"
        )
