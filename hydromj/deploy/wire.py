"""The UDP wire format between the physics process and the learner processes.

Every datagram is a fixed little-endian header and a payload: float64 values
for the per-instant data, UTF-8 JSON for the few control messages. Header:

=============  ======  ==========================================================
field          type    meaning
=============  ======  ==========================================================
magic          4 s     ``HMJ1``
kind           u8      :data:`KINDS`
sender         u8      0 the physics process, i + 1 the learner of ram i (0-based i)
flags          u16     bit 0: the message is lost (lock-step loss emulation)
seq            u32     learning-instant sequence number (ping / pong: the round; other control: 0)
sent_s         f64     sending time on the physics process's clock [s]
deliver        f64     lock step: the instant it arrives at; real time: its arrival time [s]
=============  ======  ==========================================================

With a key (``deploy.key`` or ``HYDROMJ_DEPLOY_KEY``) every datagram ends in a
32-byte HMAC-SHA256 tag over header and payload, under the run's key
(:func:`run_key`: the user's key and the run's token).

No pickle: a datagram from elsewhere on the network can only be a malformed
packet (dropped), never code. :class:`Gate` is the one place where a role
decides what it takes: its peers' datagrams of the kinds, sizes and sequence
numbers it expects; everything else is dropped and counted.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import socket
import struct
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

MAGIC = b"HMJ1"
HEADER = struct.Struct("<4sBBHIdd")
KINDS = {
    "hello": 1,
    "start": 2,
    "ping": 3,
    "pong": 4,
    "sense": 5,
    "act": 6,
    "msg": 7,
    "stop": 8,
    "bye": 9,
    "beat": 10,
    "ready": 11,
}
KIND_NAMES = {v: k for k, v in KINDS.items()}
JSON_KINDS = ("hello", "start", "bye", "ready")
"""Kinds whose payload is a JSON object (the others carry float64 values)."""
TAG_BYTES = 32
"""Length of the HMAC-SHA256 tag that ends every datagram of a keyed run [bytes]."""
LOST = 1
TOKEN_ENV = "HYDROMJ_DEPLOY_TOKEN"
"""Environment variable that hands a learner process its run's token."""
KEY_ENV = "HYDROMJ_DEPLOY_KEY"
"""Environment variable holding the key that authenticates datagrams (``deploy.key`` wins when set)."""
MAX_DATAGRAM = 65000
"""Largest datagram sent [bytes] (IPv4 UDP allows 65507)."""


@dataclass
class Packet:
    """One datagram."""

    kind: str
    sender: int
    seq: int = 0
    sent_s: float = 0.0
    deliver: float = 0.0
    flags: int = 0
    values: np.ndarray | None = None
    """float64 payload (data kinds)."""
    info: dict[str, Any] | None = None
    """JSON payload (:data:`JSON_KINDS`)."""

    def encode(self, key: bytes | None = None) -> bytes:
        """The datagram's bytes; with ``key`` (the run's key, :func:`run_key`) its tag appended."""
        head = HEADER.pack(MAGIC, KINDS[self.kind], self.sender, self.flags, self.seq, self.sent_s, self.deliver)
        body = (
            json.dumps(self.info).encode()
            if self.info is not None
            else np.ascontiguousarray(self.values if self.values is not None else [], dtype="<f8").tobytes()
        )
        size = len(head) + len(body) + (TAG_BYTES if key is not None else 0)
        if size > MAX_DATAGRAM:
            raise ValueError(
                f"{self.kind} packet of {size} bytes: more than one datagram "
                f"({MAX_DATAGRAM}); run fewer trials per deployment"
            )
        return head + body + (tag(key, head + body) if key is not None else b"")

    @classmethod
    def decode(cls, data: bytes, key: bytes | None = None) -> Packet | None:
        """A packet, or None for anything that is not one of ours (never raises).

        With ``key``, a datagram whose last :data:`TAG_BYTES` are not the tag of the rest is not ours.
        A JSON payload must be an object (a dict).
        """
        if key is not None:
            data, mac = data[:-TAG_BYTES], data[-TAG_BYTES:]
            if len(mac) < TAG_BYTES or not hmac.compare_digest(mac, tag(key, data)):
                return None
        if len(data) < HEADER.size:
            return None
        magic, kind, sender, flags, seq, sent_s, deliver = HEADER.unpack_from(data)
        if magic != MAGIC or kind not in KIND_NAMES:
            return None
        name = KIND_NAMES[kind]
        body = data[HEADER.size :]
        if name in JSON_KINDS:
            try:
                info = json.loads(body.decode())
            except (ValueError, RecursionError):  # not UTF-8 / not JSON / nested too deep
                return None
            return cls(name, sender, seq, sent_s, deliver, flags, info=info) if isinstance(info, dict) else None
        if len(body) % 8:
            return None
        return cls(name, sender, seq, sent_s, deliver, flags, values=np.frombuffer(body, dtype="<f8").copy())


def run_key(key: str | None, token: str) -> bytes | None:
    """The key that tags a run's datagrams: HMAC-SHA256 of the run's ``token`` under the user's ``key``.

    A datagram of another run (another token) fails verification even under the same user key.
    None without a key (datagrams carry no tag).
    """
    return hmac.new(key.encode(), token.encode(), hashlib.sha256).digest() if key else None


def tag(key: bytes, data: bytes) -> bytes:
    """The HMAC-SHA256 tag of ``data`` (a datagram's header and payload) under the run's ``key``."""
    return hmac.new(key, data, hashlib.sha256).digest()


Address = tuple[str, int]
"""A UDP socket's (host, port)."""


@dataclass(frozen=True)
class Expect:
    """What a datagram of one kind must be for a :class:`Gate` to admit it."""

    senders: tuple[int, ...]
    """Who may send it (0: the physics, i + 1: the learner of ram i)."""
    values: int | None = 0
    """How many float64 values it carries (None: a JSON object, :data:`JSON_KINDS`)."""
    fields: tuple[tuple[str, type | tuple[type, ...]], ...] = ()
    """JSON: the keys the object must have, with their types."""
    ordered: bool = False
    """Its sequence number must exceed the last admitted one of its kind from its sender, and not exceed
    :attr:`Gate.ceiling` (a replay, or a datagram for an instant not yet reached, is refused)."""
    introduces: bool = False
    """It may come from a sender whose address is not pinned yet, if it carries the run's token
    (JSON ``token``); the gate then pins that sender to its source address."""


@dataclass
class Gate:
    """What one role admits: datagrams that decode (tag included), of an expected kind and sender, from that
    sender's pinned address, of the expected size or fields, and in sequence. Everything else is dropped and
    counted in :attr:`rejected`; nothing a stranger sends raises.

    Args:
      token: the run's random token, which the physics hands to the learners it starts (in their
        environment); it travels only inside hello and start.
      key: the run's key (:func:`run_key`); None: datagrams are untagged.
      expect: kind -> what it must be; a role replaces it as its protocol moves on.
      peers: sender -> pinned source address.
    """

    token: str
    key: bytes | None = None
    expect: dict[str, Expect] = field(default_factory=dict)
    peers: dict[int, Address] = field(default_factory=dict)
    ceiling: int | None = None
    """The highest sequence number an ordered kind may carry (None: no limit)."""
    rejected: int = 0
    """Datagrams dropped so far."""
    _last: dict[tuple[str, int], int] = field(default_factory=dict)

    def admit(self, data: bytes, address: Address) -> Packet | None:
        """The packet, or None (counted) for anything this role does not expect from where it came."""
        packet = Packet.decode(data, self.key)
        if packet is None or not self._fits(packet, (str(address[0]), int(address[1]))):
            self.rejected += 1
            return None
        return packet

    def _fits(self, p: Packet, address: Address) -> bool:
        e = self.expect.get(p.kind)
        if e is None or p.sender not in e.senders:
            return False
        pinned = self.peers.get(p.sender)
        if (pinned is None and not e.introduces) or (pinned is not None and pinned != address):
            return False
        if e.values is None:
            if p.info is None or not all(isinstance(p.info.get(k), t) for k, t in e.fields):
                return False
        elif p.values is None or p.values.size != e.values:
            return False
        if e.introduces:
            token = p.info.get("token") if p.info is not None else None
            if not (isinstance(token, str) and hmac.compare_digest(token.encode(), self.token.encode())):
                return False
        if e.ordered:
            last = self._last.get((p.kind, p.sender), -1)
            if p.seq <= last or (self.ceiling is not None and p.seq > self.ceiling):
                return False
            self._last[(p.kind, p.sender)] = p.seq
        if pinned is None:
            self.peers[p.sender] = address
        return True


NUMBER = (int, float)
"""A JSON number's Python types."""


def physics_expects(n_rams: int, n_trials: int, *, running: bool) -> dict[str, Expect]:
    """What the physics admits from its learners: hello, ping, ready during the start; then act and bye."""
    learners = tuple(range(1, n_rams + 1))
    if not running:
        return {
            "hello": Expect(learners, None, (("ram", int), ("token", str)), introduces=True),
            "ping": Expect(learners, ordered=True),
            "ready": Expect(learners, None, (("ram", int), ("clock_offset_s", NUMBER), ("startup_s", NUMBER))),
        }
    return {
        "act": Expect(learners, 3 * n_trials, ordered=True),
        "bye": Expect(learners, None, (("ram", int), ("comm_timeouts", list), ("rejected_datagrams", int))),
    }


def learner_expects(ram: int, n_rams: int = 0, n_trials: int = 0, *, running: bool) -> dict[str, Expect]:
    """What learner ``ram`` (0-based) admits: start (it pins the physics) and pong; then beat, sense and stop
    from the physics and msg from its peers."""
    if not running:
        return {
            "start": Expect(
                (0,),
                None,
                (("trials", int), ("rams", int), ("max_force", list), ("peers", dict), ("mode", str), ("token", str)),
                introduces=True,
            ),
            "pong": Expect((0,), ordered=True),
        }
    peers = tuple(j + 1 for j in range(n_rams) if j != ram)
    return {
        "beat": Expect((0,), n_rams),  # who is alive, ram order
        "stop": Expect((0,)),
        "sense": Expect((0,), 1 + n_rams + 4 * n_trials, ordered=True),
        "msg": Expect(peers, n_trials, ordered=True),
    }


def data_bytes(n_values: int) -> int:
    """Size of a data datagram of ``n_values`` float64 values, its tag included [bytes]."""
    return HEADER.size + 8 * n_values + TAG_BYTES


class Endpoint:
    """A bound UDP socket that sends and receives :class:`Packet` s.

    Args:
      host: address to bind (``127.0.0.1``: loopback).
      port: port to bind (0: any free one).
      key: the run's key (:func:`run_key`): sent datagrams are tagged with it; None: untagged.
      gate: what :meth:`receive` admits (None: every datagram that decodes under ``key``).
    """

    def __init__(self, host: str, port: int = 0, key: bytes | None = None, gate: Gate | None = None) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.sock.bind((host, int(port)))
        self.address: Address = self.sock.getsockname()
        self.key, self.gate = key, gate

    def send(self, packet: Packet, address: Address) -> None:
        """Send one packet (a full socket buffer or an unreachable peer drops it, as UDP does)."""
        data = packet.encode(self.key)
        try:
            self.sock.sendto(data, address)
        except OSError:
            pass

    def receive(self, timeout_s: float | None) -> tuple[Packet | None, Address | None]:
        """The next admitted packet and its sender's address; ``(None, None)`` after ``timeout_s`` [s]
        (0: only what has arrived; None: wait for ever). Datagrams the gate refuses are skipped."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            self.sock.settimeout(None if deadline is None else max(0.0, deadline - time.monotonic()))
            try:
                data, address = self.sock.recvfrom(MAX_DATAGRAM + 1024)
            except (TimeoutError, BlockingIOError):
                return None, None
            except ConnectionRefusedError:  # an ICMP error from an earlier send on some platforms
                return None, None
            packet = self.gate.admit(data, address) if self.gate is not None else Packet.decode(data, self.key)
            if packet is not None:
                return packet, address

    def close(self) -> None:
        """Release the socket."""
        self.sock.close()
