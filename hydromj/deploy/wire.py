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
seq            u32     learning-instant sequence number (control messages: 0)
sent_s         f64     sending time on the physics process's clock [s]
deliver        f64     lock step: the instant it arrives at; real time: its arrival time [s]
=============  ======  ==========================================================

No pickle: a datagram from elsewhere on the network can only be a malformed
packet (dropped), never code.
"""

from __future__ import annotations

import json
import socket
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

MAGIC = b"HMJ1"
HEADER = struct.Struct("<4sBBHIdd")
KINDS = {"hello": 1, "start": 2, "ping": 3, "pong": 4, "sense": 5, "act": 6, "msg": 7, "stop": 8, "bye": 9, "beat": 10}
KIND_NAMES = {v: k for k, v in KINDS.items()}
LOST = 1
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
    """JSON payload (hello, start, bye)."""

    def encode(self) -> bytes:
        """The datagram's bytes."""
        head = HEADER.pack(MAGIC, KINDS[self.kind], self.sender, self.flags, self.seq, self.sent_s, self.deliver)
        body = (json.dumps(self.info).encode() if self.info is not None
                else np.ascontiguousarray(self.values if self.values is not None else [], dtype="<f8").tobytes())
        if len(head) + len(body) > MAX_DATAGRAM:
            raise ValueError(f"{self.kind} packet of {len(head) + len(body)} bytes: more than one datagram "
                             f"({MAX_DATAGRAM}); run fewer trials per deployment")
        return head + body

    @classmethod
    def decode(cls, data: bytes) -> "Packet | None":
        """A packet, or None for anything that is not one of ours."""
        if len(data) < HEADER.size:
            return None
        magic, kind, sender, flags, seq, sent_s, deliver = HEADER.unpack_from(data)
        if magic != MAGIC or kind not in KIND_NAMES:
            return None
        name = KIND_NAMES[kind]
        body = data[HEADER.size:]
        if name in ("hello", "start", "bye"):
            try:
                return cls(name, sender, seq, sent_s, deliver, flags, info=json.loads(body.decode()))
            except ValueError:
                return None
        if len(body) % 8:
            return None
        return cls(name, sender, seq, sent_s, deliver, flags, values=np.frombuffer(body, dtype="<f8").copy())


def data_bytes(n_values: int) -> int:
    """Size of a data datagram of ``n_values`` float64 values [bytes]."""
    return HEADER.size + 8 * n_values


class Endpoint:
    """A bound UDP socket that sends and receives :class:`Packet` s.

    Args:
      host: address to bind (``127.0.0.1``: loopback).
      port: port to bind (0: any free one).
    """

    def __init__(self, host: str, port: int = 0) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.sock.bind((host, int(port)))
        self.address: tuple[str, int] = self.sock.getsockname()

    def send(self, packet: Packet, address: tuple[str, int]) -> None:
        """Send one packet (a full socket buffer or an unreachable peer drops it, as UDP does)."""
        data = packet.encode()
        try:
            self.sock.sendto(data, address)
        except OSError:
            pass

    def receive(self, timeout_s: float | None) -> tuple[Packet | None, tuple[str, int] | None]:
        """The next packet and its sender's address; ``(None, None)`` after ``timeout_s`` (0: don't wait)."""
        self.sock.settimeout(timeout_s)
        try:
            data, address = self.sock.recvfrom(MAX_DATAGRAM + 1024)
        except (socket.timeout, BlockingIOError):
            return None, None
        except ConnectionRefusedError:  # an ICMP error from an earlier send on some platforms
            return None, None
        return Packet.decode(data), address

    def close(self) -> None:
        """Release the socket."""
        self.sock.close()
