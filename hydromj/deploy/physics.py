"""``python -m hydromj.deploy [key=value ...]``: the physics process and one learner process per ram, over UDP.

Examples::

    python -m hydromj.deploy task=sine comm=true seed=3 deploy.mode=lockstep outdir=runs/deploy
    python -m hydromj.deploy task=sine comm=true trials=20 deploy.mode=realtime net.loss=0.1 net.delay_s=0.01

This process runs MuJoCo and the hydraulics (the same :func:`hydromj.runner.run`
loop as ``hydromj.train``) and starts one learner process per ram
(``hydromj.deploy.learner``); each learner handles its ram in all ``trials``
rigs. Start: every learner says hello, gets its peers' addresses, synchronises
its clock with pings, and says ready. Each learning instant the physics sends
learner i only ram i's readings and gets back its corrections.

``deploy.mode=lockstep`` waits for every learner each instant (and the learners
for each other's messages): the metrics equal those of ``python -m hydromj.train``
with the same overrides. ``deploy.mode=realtime`` paces the physics at the
control period in wall time; a correction is used as soon as it arrives (within
``deploy.act_budget_s`` of the instant, else from the next period), and a learner
waits at most ``deploy.message_wait_s`` for its peers' messages of the instant. A learner
that stops answering for ``deploy.timeout_s`` is lost: its ram is held on P
control (dx = 0) for the rest of the run, the event goes into ``metrics.json``,
and the other learners' message timeout (``comm.timeout_s``) leaves them on
their own reward. If this process dies, the learners stop after
``deploy.timeout_s`` of silence.

The physics takes datagrams only from the learners it started: each gets a
random token in its environment and echoes it in its hello; from then on every
datagram must come from the address pinned at the handshake, be of the kind,
size and sequence number expected (:class:`hydromj.deploy.wire.Gate`), and
with ``deploy.key`` (or ``HYDROMJ_DEPLOY_KEY``) carry a valid HMAC-SHA256 tag;
anything else is dropped and counted (``deploy.rejected_datagrams``). A
correction beyond ``deploy.max_correction_m`` or non-finite is refused (the
ram holds its last valid one; ``deploy.refused_corrections``).

Writes ``metrics.json`` (the train metrics plus ``deploy``: events, learner step
times, message latencies, rejected datagrams), ``config.yaml`` (``deploy.key``
as ``***``), ``run.png`` and ``recording.mcap`` to ``outdir``; no checkpoint (the
weights live in the learners). Bad input: one line, exit 2.
"""

from __future__ import annotations

import copy
import os
import secrets
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hydromj import cli, faults
from hydromj import config as config_mod
from hydromj.agents import get_spec, specs
from hydromj.deploy.wire import (
    KEY_ENV,
    MAX_DATAGRAM,
    TOKEN_ENV,
    Endpoint,
    Gate,
    Packet,
    data_bytes,
    physics_expects,
    run_key,
)
from hydromj.protocol import first_correction_s

if TYPE_CHECKING:
    from hydromj.records import Observer
    from hydromj.runner import Episode

MODES = ("lockstep", "realtime")
EXIT_POLL_S = 0.02
"""How often the physics checks, while it waits for corrections, whether a learner's process has ended [s]."""
REDACTED = "***"
"""What the outputs show for a ``deploy.key`` that is set."""


def check(cfg: DictConfig) -> None:
    """Deployment settings that cannot work: one-line ConfigError."""
    err = config_mod.ConfigError
    d, net = cfg.deploy, cfg.net
    if d.mode not in MODES:
        raise err(f"deploy.mode={d.mode}: allowed: {', '.join(MODES)}")
    if not cfg.learn.enabled or not get_spec(str(cfg.agent)).deployable:
        deployable = [s.name for s in specs() if s.deployable]
        raise err(
            f"agent={cfg.agent}, learn.enabled={cfg.learn.enabled}: deploy runs learners that act on their own "
            f"sensors, one a process (agent={', '.join(deployable)}, learn=true)"
        )
    if cfg.comm.drop_prob != 0:
        raise err(f"comm.drop_prob={cfg.comm.drop_prob}: deploy loses real messages; use net.loss")

    comm_faults = [k for k in faults.COMM_KINDS if cfg.faults[k].enabled]
    if comm_faults:
        raise err(
            f"faults.{comm_faults[0]}.enabled=true: deploy's links are real; use net.loss / net.delay_s / net.jitter_s"
        )
    if not 0.0 <= net.loss < 1.0:
        raise err(f"net.loss={net.loss}: must be in [0, 1)")
    for key in ("delay_s", "jitter_s"):
        if not (np.isfinite(net[key]) and net[key] >= 0):
            raise err(f"net.{key}={net[key]}: must be a number >= 0 [s]")
    for key in ("timeout_s", "start_timeout_s", "act_budget_s", "message_wait_s"):
        if not (np.isfinite(d[key]) and d[key] > 0):
            raise err(f"deploy.{key}={d[key]}: must be a number > 0 [s]")
    n = config_mod.n_agents(cfg)
    if d.learner_ports and len(d.learner_ports) != n:
        raise err(f"deploy.learner_ports={list(d.learner_ports)}: give {n} ports, one per ram (or none)")
    for key, port in [
        ("deploy.port", d.port),
        *((f"deploy.learner_ports[{i}]", p) for i, p in enumerate(d.learner_ports)),
    ]:
        if not 0 <= int(port) <= 65535:
            raise err(f"{key}={port}: must be a UDP port in [0, 65535] (0: any free one)")
    period = config_mod.learning_period(cfg)
    if d.mode == "realtime" and not d.message_wait_s < d.act_budget_s < period:
        raise err(
            f"deploy.act_budget_s={d.act_budget_s}: must lie between deploy.message_wait_s={d.message_wait_s} "
            f"(the learners wait that long within it) and the control period {period:g} s"
        )
    if data_bytes(1 + n + 4 * int(cfg.trials)) > MAX_DATAGRAM:
        raise err(
            f"trials={cfg.trials}: one instant's readings must fit a UDP datagram; at most "
            f"{(MAX_DATAGRAM - data_bytes(1 + n)) // 32} trials per deployment"
        )
    if not (np.isfinite(d.max_correction_m) and d.max_correction_m > 0):
        raise err(f"deploy.max_correction_m={d.max_correction_m}: must be a number > 0 [m]")
    if d.key is not None and not str(d.key):
        raise err("deploy.key is empty: give a non-empty string, or null (then HYDROMJ_DEPLOY_KEY, else no key)")
    if cfg.render:
        raise err("render=true: not with deploy (render a train run of the same seed)")


class RemoteLearners:
    """The learners of a run, in their own processes: the interface of :class:`hydromj.learning.LearningLoop`.

    Args:
      cfg: the run config.
      episode: the physics' episode (B, N, F_max).
      endpoint: the physics process's socket.
      processes: the learner processes, ram order.
      addresses: their sockets, ram order.
      clock: the physics clock [s].
      heartbeat: keeps the learners told that the physics lives while it waits for a lost one.
    """

    def __init__(
        self,
        cfg: DictConfig,
        episode: Episode,
        endpoint: Endpoint,
        processes: list[subprocess.Popen],
        addresses: list[tuple[str, int]],
        clock: Callable[[], float],
        heartbeat: Heartbeat,
    ) -> None:
        self.cfg, self.endpoint, self.processes, self.addresses, self.clock = cfg, endpoint, processes, addresses, clock
        self.heartbeat = heartbeat
        self.n_trials, self.n_rams = episode.n_rigs, episode.n_rams
        self.realtime = cfg.deploy.mode == "realtime"
        self.timeout_s = float(cfg.deploy.timeout_s)
        self.budget_s = float(cfg.deploy.act_budget_s)
        self.max_correction_m = float(cfg.deploy.max_correction_m)
        self.refused = np.zeros(self.n_rams, dtype=np.int64)
        """Corrections refused per ram (non-finite or beyond ``deploy.max_correction_m``)."""
        self.alive = np.ones(self.n_rams, dtype=bool)
        """Which learners are still in the run (the heartbeats carry it to the others)."""
        if heartbeat is not None:  # (None: a unit test of the corrections alone)
            heartbeat.alive = self.alive
        self.dx = np.zeros((self.n_trials, self.n_rams))
        self._interventions = np.zeros((self.n_trials, self.n_rams))
        self._nonfinite = np.zeros((self.n_trials, self.n_rams))
        self._last_heard = np.full(self.n_rams, np.inf)
        self._baseline: np.ndarray | None = None
        self.instant = 0
        self.events: list[dict] = []
        self.late_acts = 0
        self.round_trips_s: list[float] = []
        self.signals: dict[str, np.ndarray] = {}
        self.started = False
        self.first_instant_s = 0.0

    def start(self, baseline_peak_force: np.ndarray) -> None:
        """Corrections begin: each learner gets its ram's P-only peak with its first readings."""
        self.started = True
        self._baseline = np.asarray(baseline_peak_force, dtype=np.float64).reshape(self.n_trials, -1)
        self._last_heard[:] = time.monotonic()
        print(
            f"corrections start at t = {self.first_instant_s:g} s: the learners take over", file=sys.stderr, flush=True
        )

    def step(
        self,
        *,
        update: bool,
        force: np.ndarray,
        previous_force: np.ndarray,
        trajectory_error: np.ndarray,
        correction: np.ndarray,
    ) -> np.ndarray:  # noqa: ARG002 (each learner keeps its own dx)
        """Send each live learner its readings of this instant; return the newest corrections ``(B, N)`` [m]."""
        assert self._baseline is not None and self.endpoint.gate is not None  # start() first; a gated endpoint
        k = self.instant
        self.instant += 1
        self._lose_ended(k)  # a learner that died since the last instant gets no readings, and its peers know it
        sent = time.monotonic()
        head = np.concatenate([[1.0 if update else 0.0], self.alive.astype(np.float64)])
        for live in np.flatnonzero(self.alive):
            values = np.concatenate(
                [head, force[:, live], previous_force[:, live], trajectory_error[:, live], self._baseline[:, live]]
            )
            self.endpoint.send(Packet("sense", 0, seq=k, sent_s=self.clock(), values=values), self.addresses[live])
        waiting = set(np.flatnonzero(self.alive).tolist())
        deadline = sent + (self.budget_s if self.realtime else self.timeout_s)
        self.endpoint.gate.ceiling = k  # no correction for an instant not yet sent
        while waiting:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            packet, _ = self.endpoint.receive(min(left, EXIT_POLL_S))
            if self._lose_ended(k):  # its peers stop waiting for its messages: they answer in time
                waiting &= set(np.flatnonzero(self.alive).tolist())
            self.heartbeat.maybe()
            if packet is None:
                continue
            r = packet.sender - 1  # the gate admits acts (and byes) of learners 1..N only
            if packet.kind != "act" or not self.alive[r]:
                continue
            self._take(packet, r)
            if packet.seq == k:
                waiting.discard(r)
                self.round_trips_s.append(time.monotonic() - sent)
            else:
                self.late_acts += 1
        self._lose_ended(k)
        now = time.monotonic()
        for silent in np.flatnonzero(self.alive).tolist():
            if now - self._last_heard[silent] > self.timeout_s:
                self._lose(silent, k, f"silent for {self.timeout_s:g} s")
        return self.dx.copy()

    def _lose_ended(self, k: int) -> bool:
        """Lose every live learner whose process has ended (at instant ``k``); True if there was one."""
        ended = [r for r in np.flatnonzero(self.alive).tolist() if self.processes[r].poll() is not None]
        for r in ended:
            self._lose(r, k, f"exited with status {self.processes[r].returncode}")
        return bool(ended)

    def _lose(self, r: int, k: int, why: str) -> None:
        """Learner ``r`` (0-based) is out of the run from instant ``k``: its ram holds on P control, the event is
        recorded, and the others are told at once (a heartbeat carries who is alive)."""
        self.alive[r] = False
        self.dx[:, r] = 0.0  # held on P control from now on
        t = self.first_instant_s + k / float(self.cfg.learn.rate_hz)
        self.events.append({"kind": "learner_lost", "ram": r + 1, "t_s": t, "why": why})
        print(f"learner {r + 1} lost at t = {t:.2f} s ({why}); its ram holds on P control", file=sys.stderr)
        self.heartbeat.beat()

    def _take(self, packet: Packet, r: int) -> None:
        """Take ram ``r``'s corrections [m] and counts; a correction that is non-finite or beyond the bound
        is refused (the trial keeps its last valid one)."""
        v = packet.values
        assert v is not None  # acts carry values
        b = self.n_trials
        valid = np.abs(v[:b]) <= self.max_correction_m  # False for NaN
        self.refused[r] += int(np.count_nonzero(~valid))
        self.dx[:, r] = np.where(valid, v[:b], self.dx[:, r])
        self._interventions[:, r] = v[b : 2 * b]
        self._nonfinite[:, r] = v[2 * b : 3 * b]
        self._last_heard[r] = time.monotonic()

    @property
    def interventions(self) -> np.ndarray:
        """``(B,)`` safety interventions per trial, all rams (as each learner last reported)."""
        return self._interventions.sum(axis=1).astype(np.int64)

    def fault_counts(self) -> dict[str, np.ndarray]:
        """Per-trial counts; ``comm_timeouts`` summed over the rams' own counts (filled in by :meth:`finish`)."""
        return {
            "nonfinite_resets": self._nonfinite.sum(axis=1).astype(np.int64),
            "comm_timeouts": getattr(self, "_timeouts", np.zeros(self.n_trials, dtype=np.int64)),
        }

    def weights(self) -> None:
        """The weights stay in the learner processes."""
        return None

    def finish(self) -> list[dict]:
        """Tell every learner to stop; collect their statistics."""
        stats: dict[int, dict] = {}
        deadline = time.monotonic() + 5.0
        for r in np.flatnonzero(self.alive):
            self.endpoint.send(Packet("stop", 0), self.addresses[r])
        while len(stats) < int(self.alive.sum()) and time.monotonic() < deadline:
            packet, _ = self.endpoint.receive(max(0.0, deadline - time.monotonic()))
            if packet is not None and packet.kind == "bye":
                assert packet.info is not None  # a JSON kind
                stats[packet.sender - 1] = packet.info
            elif packet is not None and packet.kind == "act":
                continue
        self._timeouts = (
            np.sum([s["comm_timeouts"] for s in stats.values()], axis=0).astype(np.int64)
            if stats
            else np.zeros(self.n_trials, dtype=np.int64)
        )
        return [stats[r] for r in sorted(stats)]


class Heartbeat:
    """Observer that tells the learners the physics is alive while they have nothing to do (the baseline).

    Each beat carries which learners are alive (1.0 / 0.0, ram order), so that a learner waiting for a lost
    peer's message stops waiting as soon as the physics knows (:meth:`RemoteLearners.step`).
    """

    def __init__(self, endpoint: Endpoint, addresses: list[tuple[str, int]], every_s: float) -> None:
        self.endpoint, self.addresses, self.every_s, self._last = endpoint, addresses, every_s, time.monotonic()
        self.alive = np.ones(len(addresses), dtype=bool)
        """Which learners are alive (shared with :class:`RemoteLearners`)."""

    def on_period(self, record) -> None:  # noqa: ARG002
        self.maybe()

    def maybe(self) -> None:
        """Send a heartbeat if the last one is ``every_s`` old (also while waiting for a lost learner)."""
        if time.monotonic() - self._last >= self.every_s:
            self.beat()

    def beat(self) -> None:
        """Send a heartbeat, with who is alive, to every live learner now."""
        self._last = time.monotonic()
        flags = self.alive.astype(np.float64)
        for r in np.flatnonzero(self.alive):
            self.endpoint.send(Packet("beat", 0, values=flags), self.addresses[r])


class Pacer:
    """Observer that holds each control period to its wall-clock slot (``deploy.mode=realtime``)."""

    def __init__(self, period_s: float, start: float) -> None:
        self.period_s, self.start, self.periods, self.overruns = period_s, start, 0, 0

    def on_period(self, record) -> None:  # noqa: ARG002
        self.periods += 1
        wait = self.start + self.periods * self.period_s - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        else:
            self.overruns += 1


def deploy_key(cfg: DictConfig) -> str | None:
    """The key that authenticates the run's datagrams: ``deploy.key`` if set, else ``HYDROMJ_DEPLOY_KEY``
    (empty: none), else None."""
    return str(cfg.deploy.key) if cfg.deploy.key is not None else (os.environ.get(KEY_ENV) or None)


def redacted(cfg: DictConfig) -> DictConfig:
    """``cfg`` as the outputs show it: a ``deploy.key`` that is set reads ``***``."""
    if cfg.deploy.key is None:
        return cfg
    shown = copy.deepcopy(cfg)
    OmegaConf.set_readonly(shown, False)
    shown.deploy.key = REDACTED
    OmegaConf.set_readonly(shown, True)
    return shown


def _spawn(
    cfg: DictConfig, endpoint: Endpoint, config_path: Path, n_rams: int, token: str, key: str | None
) -> list[subprocess.Popen]:
    """Start the learners; each gets the run's token and key in its environment (not on its command line)."""
    ports = list(cfg.deploy.learner_ports) or [0] * n_rams
    env = dict(os.environ)
    env[TOKEN_ENV] = token
    env.pop(KEY_ENV, None)
    if key is not None:
        env[KEY_ENV] = key
    env.setdefault("PYTHONPATH", "")
    here = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join([p for p in (here, env["PYTHONPATH"]) if p])
    host, port = endpoint.address
    return [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "hydromj.deploy.learner",
                "--config",
                str(config_path),
                "--ram",
                str(r),
                "--physics",
                f"{host}:{port}",
                "--host",
                str(cfg.deploy.learner_host),
                "--port",
                str(ports[r]),
            ],
            env=env,
        )
        for r in range(n_rams)
    ]


def _handshake(cfg: DictConfig, endpoint: Endpoint, processes: list[subprocess.Popen], max_force, clock) -> tuple:
    """hello -> start -> pings -> ready, for every learner; returns (addresses, handshake info).

    The endpoint's gate admits a hello only with the run's token and pins its sender to its address.
    """
    n = len(processes)
    addresses: dict[int, tuple[str, int]] = {}
    ready: dict[int, dict] = {}
    deadline = time.monotonic() + float(cfg.deploy.start_timeout_s)
    started = False
    while len(ready) < n:
        exited = [f"{r + 1} (status {p.returncode})" for r, p in enumerate(processes) if p.poll() is not None]
        if exited:
            raise RuntimeError(f"learner(s) {', '.join(exited)} exited during start-up")
        if time.monotonic() > deadline:
            raise RuntimeError(
                f"the learners did not start within deploy.start_timeout_s={cfg.deploy.start_timeout_s:g} s"
            )
        packet, address = endpoint.receive(0.2)
        if packet is None:
            continue
        assert address is not None  # it comes with every packet
        r = packet.sender - 1
        if packet.kind == "ready":
            assert packet.info is not None  # a JSON kind
            ready[r] = packet.info
        elif packet.kind == "hello":
            addresses[r] = address
        elif packet.kind == "ping":
            endpoint.send(Packet("pong", 0, seq=packet.seq, sent_s=packet.sent_s, deliver=clock()), address)
        if len(addresses) == n and not started:
            assert endpoint.gate is not None  # the physics' endpoint is gated
            started = True
            info = {
                "trials": int(cfg.trials),
                "rams": n,
                "max_force": [float(f) for f in max_force],
                "peers": {str(j): list(a) for j, a in addresses.items()},
                "mode": str(cfg.deploy.mode),
                "token": endpoint.gate.token,
            }
            for a in addresses.values():
                endpoint.send(Packet("start", 0, info=info), a)
    return [addresses[r] for r in range(n)], ready


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit status."""
    from hydromj.results import default_outdir  # start-up: the outputs' imports only once the config is valid

    return cli.main(cli.App("deploy_app", __doc__, _deploy, default_outdir, check=check), argv)


def _deploy(cfg: DictConfig, rig, outdir: Path) -> int:
    """The physics process of one deployment (its learners started, handshaken, stopped) -> exit status."""
    from hydromj.outputs import staged_directory  # start-up: only when results are written
    from hydromj.results import (  # start-up: the outputs' imports only once the config is valid
        mcap_recorder,
        print_summary,
        write_results,
    )
    from hydromj.runner import run  # start-up: the run loop (MuJoCo, numba) only once the config is valid

    n_rams = rig.n_rams
    key = deploy_key(cfg)
    token = secrets.token_hex(16)
    gate = Gate(token, run_key(key, token), physics_expects(n_rams, int(cfg.trials), running=False))
    try:
        endpoint = Endpoint(str(cfg.deploy.host), int(cfg.deploy.port), key=gate.key, gate=gate)
    except OSError as exc:
        print(
            f"error: deploy.host={cfg.deploy.host}, deploy.port={cfg.deploy.port}: cannot bind ({exc.strerror})",
            file=sys.stderr,
        )
        return 2
    origin = time.monotonic()

    def clock() -> float:
        return time.monotonic() - origin

    with tempfile.TemporaryDirectory(prefix="hydromj-deploy-") as tmp:
        config_path = Path(tmp) / "config.yaml"
        config_path.write_text(OmegaConf.to_yaml(redacted(cfg), resolve=True))  # the key goes in the environment
        processes = _spawn(cfg, endpoint, config_path, n_rams, token, key)
        remote: RemoteLearners | None = None
        try:
            max_force = rig.allowable_force(float(cfg.reward.max_force))
            addresses, ready = _handshake(cfg, endpoint, processes, max_force, clock)
            offsets = ", ".join(f"{1e3 * ready[r]['clock_offset_s']:.3f}" for r in range(n_rams))
            print(f"{n_rams} learners ready (clock offsets {offsets} ms); mode {cfg.deploy.mode}", file=sys.stderr)
            gate.expect = physics_expects(n_rams, int(cfg.trials), running=True)

            heartbeat = Heartbeat(endpoint, addresses, 0.2 * float(cfg.deploy.timeout_s))

            def learners(episode):
                nonlocal remote
                remote = RemoteLearners(cfg, episode, endpoint, processes, addresses, clock, heartbeat)
                remote.first_instant_s = first_correction_s(episode.phases)
                return remote

            with staged_directory(outdir) as stage:
                observers: list[Observer] = [heartbeat]
                recorder = mcap_recorder(cfg, rig, stage)
                if recorder is not None:
                    observers.append(recorder)
                pacer = (
                    Pacer(config_mod.learning_period(cfg), time.monotonic()) if cfg.deploy.mode == "realtime" else None
                )
                if pacer is not None:
                    observers.append(pacer)
                try:
                    result = run(cfg, observers=observers, rig=rig, learners=learners, progress=pacer is None)
                finally:
                    if recorder is not None:
                        recorder.close()
                assert remote is not None  # run() built the learners
                stats = remote.finish()
                result.extra.update(remote.fault_counts())  # the message timeouts come with the learners' goodbyes
                deploy = {
                    "mode": str(cfg.deploy.mode),
                    "events": remote.events,
                    "learners": stats,
                    "round_trip_p50_s": float(np.percentile(remote.round_trips_s, 50))
                    if remote.round_trips_s
                    else None,
                    "round_trip_p99_s": float(np.percentile(remote.round_trips_s, 99))
                    if remote.round_trips_s
                    else None,
                    "late_corrections": remote.late_acts,
                    "realtime_overruns": pacer.overruns if pacer is not None else None,
                    "handshake": [ready[r] for r in range(n_rams)],
                    "refused_corrections": {f"learner{r + 1}": int(n) for r, n in enumerate(remote.refused)},
                    "rejected_datagrams": {
                        "physics": gate.rejected,
                        **{
                            f"learner{r + 1}": next((s["rejected_datagrams"] for s in stats if s["ram"] == r + 1), None)
                            for r in range(n_rams)
                        },
                    },
                }
                write_results(redacted(cfg), result, stage, extra_metrics={"deploy": deploy})
        except RuntimeError as exc:  # a learner that never started, or exited during the start
            print(f"error: {exc}", file=sys.stderr)
            return 1
        finally:
            for p in processes:
                try:
                    p.wait(timeout=float(cfg.deploy.timeout_s) + 5.0)
                except subprocess.TimeoutExpired:
                    p.kill()
            endpoint.close()
    print_summary(cfg, result)
    for event in remote.events:
        print(f"event: {event['kind']} ram {event['ram']} at {event['t_s']:.2f} s ({event['why']})")
    print(f"results written to {outdir.resolve()}")
    return 0
