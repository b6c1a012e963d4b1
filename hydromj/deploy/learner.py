"""One ram's learner as its own process: ``python -m hydromj.deploy.learner`` (started by ``hydromj.deploy``).

It sees only its own ram's sensor stream from the physics process (the load
cell F(t), F(t - dt) and the tracking error from its encoder, for each of the
B trials), exchanges its actuator position errors with the other learners
over UDP (sequence numbers, timestamps on the clock synchronised at the
start), and sends its corrections back.

The learning itself is the in-process code, unchanged: a
:class:`hydromj.learning.LearningLoop` of B trials x N rams, whose column for
this ram is fed the real readings (the other columns are idle padding, fed
zeros and never sent: they keep every tensor the shape it has in one
process, so this ram's arithmetic is the in-process arithmetic, bit for
bit). Only its communication channel differs: :class:`NetworkChannel` sends
and receives over the sockets instead of copying arrays.

It admits only the start that carries its run's token (``HYDROMJ_DEPLOY_TOKEN``
in its environment, with the key, if any, in ``HYDROMJ_DEPLOY_KEY``), then only
datagrams from the physics and peer addresses that start fixed
(:class:`hydromj.deploy.wire.Gate`); it reports what it dropped in its bye.

Test hook: ``HYDROMJ_DEPLOY_TEST_ACT_DELAY_S``, comma-separated seconds, one per
ram (missing: 0): the learner of ram i sleeps that long before it sends each
correction (to make its corrections late in real time).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import deque
from collections.abc import Callable
from typing import cast

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hydromj.agents.comm import CommChannel
from hydromj.deploy.wire import KEY_ENV, LOST, TOKEN_ENV, Address, Endpoint, Gate, Packet, learner_expects, run_key

ACT_DELAY_ENV = "HYDROMJ_DEPLOY_TEST_ACT_DELAY_S"
"""Test hook: comma-separated delays [s], one per ram, slept before each correction is sent."""


class NetworkChannel(CommChannel):
    """A :class:`CommChannel` whose messages travel over UDP between learner processes.

    Lock step: at a sending instant the learner sends its error and waits (up
    to ``wait_s``) for every live peer's message of the same instant; a lost
    message (``net.loss``) is sent marked lost so that nobody waits for it,
    and a delayed one is held until its arrival instant. Real time: lost
    messages are not sent, and the receiver holds a delayed one until its
    arrival time; nobody waits.

    Args:
      base: the channel of the run's configuration (links, period, timeout, penalty constants).
      ram: this learner's ram (0-based).
      endpoint: its socket.
      peers: ``{ram: (host, port)}`` of the other learners.
      mode: lockstep | realtime.
      net: ``(loss, delay_s, jitter_s)`` added on the links this learner sends on.
      clock: the synchronised clock [s].
      period_s: the learning period [s].
      wait_s: how long to wait for the peers' messages of an instant (lock step: a safety net; real time:
        ``deploy.message_wait_s``, a bounded wait).
      seed: the stream of this sender's loss and delay draws.
      inbox: where packets that are not messages go (read by the learner's loop).
    """

    def __init__(
        self,
        base: CommChannel,
        *,
        ram: int,
        endpoint: Endpoint,
        peers: dict[int, tuple[str, int]],
        mode: str,
        net: tuple[float, float, float],
        clock: Callable[[], float],
        period_s: float,
        wait_s: float,
        seed: int,
        inbox: deque,
    ) -> None:
        self.__dict__.update(base.__dict__)
        self.ram, self.endpoint, self.peers, self.mode = ram, endpoint, peers, mode
        self.loss, self.delay_s, self.jitter_s = net
        self.clock, self.period_s, self.wait_s, self.inbox = clock, period_s, wait_s, inbox
        self.alive = np.ones(self.n_rams, dtype=bool)
        self._rng = np.random.default_rng(np.random.SeedSequence((seed, 7, ram)))
        self._held: list[tuple[float, int, int, np.ndarray]] = []  # (deliver, seq, sender, values)
        self._arrived: dict[int, set[int]] = {}  # seq -> senders whose message of that instant came (lost ones too)
        self.latencies_s: list[float] = []
        self.lost_sent = 0
        self.missing = 0
        self.waited_s = 0.0
        """Time spent waiting for peers' messages so far [s]."""

    def exchange(self, instant: int, actuator_errors_mm: np.ndarray, time_s: float = 0.0) -> None:
        """Send this ram's error (at a sending instant), then take in what has arrived."""
        self._now = instant
        sending = instant % self.period_instants == 0
        if sending:
            self._send(instant, np.ascontiguousarray(actuator_errors_mm[:, self.ram]))
        started = time.monotonic()
        if sending:
            self._wait_for(instant)  # lock step: until they came (or timed out); real time: a bounded wait
        else:
            self._drain(0.0)
        self.waited_s += time.monotonic() - started
        self._deliver(instant)

    def on_packet(self, packet: Packet) -> None:
        """Hold a message until it is due (a lost one is dropped)."""
        self._arrived.setdefault(packet.seq, set()).add(packet.sender - 1)
        if packet.flags & LOST:
            return
        assert packet.values is not None  # a message carries values (only JSON kinds carry info)
        self._held.append((packet.deliver, packet.seq, packet.sender - 1, packet.values))
        self.latencies_s.append(self.clock() - packet.sent_s)

    def _send(self, instant: int, own: np.ndarray) -> None:
        for j, address in self.peers.items():
            if not (self.links[j, self.ram] and self.alive[j]):
                continue
            lost = self.loss > 0 and self._rng.random() < self.loss
            late = self.delay_s + (self.jitter_s * self._rng.random() if self.jitter_s > 0 else 0.0)
            self.sent += self.n_trials
            if lost:
                self.lost_sent += 1
                if self.mode != "lockstep":
                    continue
            deliver = instant + round(late / self.period_s) if self.mode == "lockstep" else self.clock() + late
            self.endpoint.send(
                Packet(
                    "msg",
                    self.ram + 1,
                    seq=instant,
                    sent_s=self.clock(),
                    deliver=deliver,
                    flags=LOST if lost else 0,
                    values=own,
                ),
                address,
            )

    def _wait_for(self, instant: int) -> None:
        linked = {j for j in self.peers if self.links[self.ram, j]}
        for old in [s for s in self._arrived if s < instant]:
            del self._arrived[old]
        seen = self._arrived.setdefault(instant, set())
        deadline = time.monotonic() + self.wait_s
        while expected := {j for j in linked if self.alive[j]} - seen:  # a peer found lost meanwhile drops out
            left = deadline - time.monotonic()
            if left <= 0:
                if self.mode == "lockstep":
                    self.missing += len(expected)
                self._drain(0.0)
                return
            packet, _ = self.endpoint.receive(left)
            if packet is not None:
                self._dispatch(packet)

    def _drain(self, timeout_s: float) -> None:
        while True:
            packet, _ = self.endpoint.receive(timeout_s)
            if packet is None:
                return
            self._dispatch(packet)

    def _dispatch(self, packet: Packet) -> None:
        """A message is held for delivery; a heartbeat says who is alive (then goes on, as anything else, to
        the learner's loop)."""
        if packet.kind == "msg":
            self.on_packet(packet)
            return
        if packet.kind == "beat":
            self.take_alive(packet)
        self.inbox.append(packet)

    def take_alive(self, packet: Packet) -> None:
        """The physics' word on who is alive (a sense's head or a heartbeat): a lost peer is not waited for."""
        assert packet.values is not None  # the gate admits beats and senses with their values
        flags = packet.values[1 : 1 + self.n_rams] if packet.kind == "sense" else packet.values
        self.alive = self.alive & (flags > 0.5)  # a lost learner never comes back

    def _deliver(self, instant: int) -> None:
        now = instant if self.mode == "lockstep" else self.clock()
        due = [m for m in self._held if m[0] <= now]
        if not due:
            return
        self._held = [m for m in self._held if m[0] > now]
        for _, seq, sender, values in sorted(due, key=lambda m: m[1]):
            incoming = np.zeros((self.n_trials, self.n_rams, self.n_rams))
            incoming[:, self.ram, sender] = values
            mask = np.zeros(incoming.shape, dtype=bool)
            mask[:, self.ram, sender] = True
            self._accept(mask, seq, incoming)


def _percentile(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def clock_offset(
    endpoint: Endpoint,
    physics: Address,
    ram: int,
    rounds: int = 8,
    wait_s: float = 1.0,
    clock: Callable[[], float] = time.monotonic,
) -> tuple[float, float | None]:
    """The physics clock minus this process's ``clock`` [s], from ``rounds`` ping/pong round trips.

    Each pong carries the physics' time at its reply; the estimate of the round trip that took least
    time assumes that time fell at the round trip's midpoint, so it errs by at most half that round trip.

    Returns:
      (offset_s, round_trip_s) of that round trip; (0.0, None) if no pong came within ``wait_s`` of its ping.
    """
    best: tuple[float, float] | None = None
    for k in range(rounds):
        t0 = clock()
        endpoint.send(Packet("ping", ram + 1, seq=k, sent_s=t0), physics)
        deadline = t0 + wait_s
        while (left := deadline - clock()) > 0:
            packet, _ = endpoint.receive(left)
            if packet is not None and packet.kind == "pong" and packet.seq == k:
                t1 = clock()
                sample = (t1 - t0, packet.deliver - 0.5 * (t0 + t1))
                best = sample if best is None or sample[0] < best[0] else best
                break
    return (best[1], best[0]) if best is not None else (0.0, None)


def physics_clock(offset_s: float, clock: Callable[[], float] = time.monotonic) -> Callable[[], float]:
    """This process's reading of the physics process's clock [s]: its own ``clock`` plus ``offset_s``
    (the physics clock minus this process's, as :func:`clock_offset` estimates it)."""

    def now() -> float:
        return clock() + offset_s

    return now


def _act_delay_s(ram: int) -> float:
    """The test hook's delay for ``ram`` [s] (0 without it)."""
    delays = [d for d in os.environ.get(ACT_DELAY_ENV, "").split(",") if d.strip()]
    return float(delays[ram]) if ram < len(delays) else 0.0


def main(argv: list[str] | None = None) -> int:
    """Entry point of one learner process; returns its exit status."""
    parser = argparse.ArgumentParser(description="one ram's learner (started by python -m hydromj.deploy)")
    parser.add_argument("--config", required=True, help="the resolved run config (YAML)")
    parser.add_argument("--ram", type=int, required=True, help="0-based ram index")
    parser.add_argument("--physics", required=True, help="host:port of the physics process")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=0)
    args = parser.parse_args(argv)
    import torch  # start-up: torch (~1 s) only where a network is built

    torch.set_num_threads(1)
    from hydromj.learning import LearningLoop  # start-up: the learners (torch) only in the process that learns

    cfg = cast(DictConfig, OmegaConf.load(args.config))  # a run config: a mapping
    OmegaConf.set_readonly(cfg, True)
    host, port = args.physics.rsplit(":", 1)
    physics = (host, int(port))
    ram = args.ram
    token = os.environ.get(TOKEN_ENV, "")
    if not token:
        print(
            f"learner {ram + 1}: no {TOKEN_ENV} in the environment (python -m hydromj.deploy starts learners)",
            file=sys.stderr,
        )
        return 2
    gate = Gate(token, run_key(os.environ.get(KEY_ENV) or None, token), learner_expects(ram, running=False))
    endpoint = Endpoint(args.host, args.port, key=gate.key, gate=gate)
    start = time.monotonic()
    timeout = float(cfg.deploy.timeout_s)
    act_delay_s = _act_delay_s(ram)

    # Handshake: hello -> start (peers, F_max; it pins the physics' address); then pings for the clock offset.
    endpoint.send(
        Packet("hello", ram + 1, info={"ram": ram, "address": list(endpoint.address), "token": token}), physics
    )
    packet, sender = endpoint.receive(float(cfg.deploy.start_timeout_s))
    if packet is None:
        print(f"learner {ram + 1}: no start from the physics process at {args.physics}; stopping", file=sys.stderr)
        return 1
    assert sender is not None and packet.info is not None  # a packet comes with its address; a start with info
    physics = sender
    info = packet.info
    offset, round_trip_s = clock_offset(endpoint, physics, ram)
    clock = physics_clock(offset)
    n_trials, n_rams = int(info["trials"]), int(info["rams"])
    gate.peers.update({int(j) + 1: (str(a[0]), int(a[1])) for j, a in info["peers"].items() if int(j) != ram})
    gate.expect = learner_expects(ram, n_rams, n_trials, running=True)
    loop = LearningLoop(cfg, n_trials, n_rams, max_force=np.asarray(info["max_force"], dtype=np.float64))
    inbox: deque = deque()
    channel = None
    if loop.coordination.comm is not None:
        peers = {int(j): (a[0], int(a[1])) for j, a in info["peers"].items() if int(j) != ram}
        net = (float(cfg.net.loss), float(cfg.net.delay_s), float(cfg.net.jitter_s))
        channel = NetworkChannel(
            loop.coordination.comm,
            ram=ram,
            endpoint=endpoint,
            peers=peers,
            mode=str(cfg.deploy.mode),
            net=net,
            clock=clock,
            period_s=loop.coordination.period_s,
            wait_s=0.5 * timeout if cfg.deploy.mode == "lockstep" else float(cfg.deploy.message_wait_s),
            seed=int(cfg.seed),
            inbox=inbox,
        )
        loop.coordination.comm = channel
    endpoint.send(
        Packet(
            "ready",
            ram + 1,
            info={
                "ram": ram,
                "clock_offset_s": offset,
                "clock_round_trip_s": round_trip_s,
                "startup_s": time.monotonic() - start,
            },
        ),
        physics,
    )
    correction = np.zeros((n_trials, n_rams))
    zeros = np.zeros((n_trials, n_rams))
    step_times: list[float] = []
    compute_times: list[float] = []  # the step less its wait for peers' messages
    waited = 0.0
    # Until the physics' first heartbeat (it may still be compiling its loop) the start-up limit applies.
    silence = float(cfg.deploy.start_timeout_s)
    while True:
        packet = inbox.popleft() if inbox else endpoint.receive(silence)[0]
        if packet is None:
            print(
                f"learner {ram + 1}: the physics process has been silent for {silence:g} s; stopping", file=sys.stderr
            )
            return 0
        if packet.kind in ("beat", "sense"):
            silence = timeout
        if packet.kind == "beat" and channel is not None:
            channel.take_alive(packet)
        if packet.kind == "msg" and channel is not None:
            channel.on_packet(packet)
        elif packet.kind == "sense":
            received = time.monotonic()
            v = packet.values
            assert v is not None  # sense packets carry values
            update = bool(v[0])
            force, previous, error, baseline = (
                v[1 + n_rams + k * n_trials : 1 + n_rams + (k + 1) * n_trials] for k in range(4)
            )
            if channel is not None:
                channel.take_alive(packet)
            columns = []
            for own in (force, previous, error, baseline):
                full = zeros.copy()
                full[:, ram] = own
                columns.append(full)
            if not loop.started:
                loop.start(columns[3])
            correction = loop.step(
                update=update,
                force=columns[0],
                previous_force=columns[1],
                trajectory_error=columns[2],
                correction=correction,
            )
            if act_delay_s:
                time.sleep(act_delay_s)
            endpoint.send(
                Packet(
                    "act",
                    ram + 1,
                    seq=packet.seq,
                    sent_s=clock(),
                    values=np.concatenate(
                        [
                            correction[:, ram],
                            loop.guard.per_ram_interventions()[:, ram].astype(np.float64),
                            loop.guard.nonfinite_resets[:, ram].astype(np.float64),
                        ]
                    ),
                ),
                physics,
            )
            step_times.append(time.monotonic() - received)
            compute_times.append(step_times[-1] - (channel.waited_s - waited if channel is not None else 0.0))
            waited = channel.waited_s if channel is not None else 0.0
        elif packet.kind == "stop":
            comm = loop.coordination.comm
            stats = {
                "ram": ram + 1,
                "instants": len(step_times),
                "step_p50_s": _percentile(step_times, 50),
                "step_p99_s": _percentile(step_times, 99),
                "step_max_s": max(step_times) if step_times else None,
                "compute_p99_s": _percentile(compute_times, 99),
                "comm_timeouts": comm.timeouts.tolist() if comm is not None else [0] * n_trials,
                "rejected_datagrams": gate.rejected,
            }
            if channel is not None:
                stats.update(
                    {
                        "latency_p50_s": _percentile(channel.latencies_s, 50),
                        "latency_p99_s": _percentile(channel.latencies_s, 99),
                        "messages_received": len(channel.latencies_s),
                        "messages_lost_by_net": channel.lost_sent,
                        "messages_missing_in_lockstep": channel.missing,
                    }
                )
            endpoint.send(Packet("bye", ram + 1, info=stats), physics)
            return 0


if __name__ == "__main__":
    from hydromj.cli import end_process

    end_process(main())
