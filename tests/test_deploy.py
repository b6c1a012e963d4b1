"""Decentralised deployment (``python -m hydromj.deploy``): one physics process, one learner process per ram, UDP.

* Lock step with no loss computes what one process computes: the metrics of
  ``hydromj.train`` with the same overrides, exactly.
* The channel over the wire: lost messages are never taken, delayed ones are
  taken at their arrival instant, in sequence order.
* Killing a learner: the run finishes, its ram holds on P control, the others
  time out its messages, the event is in the metrics. Killing the physics:
  the learners stop by themselves.
* Strangers: forged and malformed datagrams sent to every role throughout a
  lock-step run are dropped and counted and change no metric; with a key,
  untagged or wrongly tagged copies are dropped too, and the key is never
  written in clear. Corrections beyond ``deploy.max_correction_m`` are refused.
* Real time: a short run finishes, reports round trips, counts the corrections
  of a learner made slow as late; the clock-offset estimate lies within half
  the round trip of the truth.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import deque
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from hydromj.agents.comm import CommChannel
from hydromj.deploy.learner import ACT_DELAY_ENV, NetworkChannel, clock_offset, physics_clock
from hydromj.deploy.physics import RemoteLearners
from hydromj.deploy.wire import (
    HEADER,
    KEY_ENV,
    KINDS,
    LOST,
    MAGIC,
    TAG_BYTES,
    TOKEN_ENV,
    Endpoint,
    Gate,
    Packet,
    learner_expects,
    physics_expects,
    run_key,
)


def _env(**extra: str) -> dict[str, str]:
    """The caller's environment (its PYTHONPATH included), less any deploy key or test hook, plus ``extra``."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONSTARTUP", KEY_ENV, ACT_DELAY_ENV)}
    return env | {"MPLBACKEND": "Agg"} | extra


def _cli(
    module: str, args: list[str], cwd: Path, timeout: float = 600, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=_env(**(env or {})),
    )


def _children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(p) for p in path.read_text().split()] if path.exists() else []


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    state = Path(f"/proc/{pid}/stat").read_text().split()[2] if Path(f"/proc/{pid}/stat").exists() else "X"
    return state != "Z"


@pytest.mark.slow
@pytest.mark.parametrize(
    "overrides",
    [
        ["task=sine", "comm=true", "seed=5"],  # the acceptance command: the whole protocol
        [
            "rig=chain",
            "rig.n_rams=3",
            "task=sine",
            "comm=true",
            "seed=2",
            "task.learn_s=5",
            "task.exploit_s=2",
            "trials=3",
            "comm.topology=neighbours",
        ],
    ],
)
def test_lockstep_metrics_equal_the_in_process_run(tmp_path, overrides):
    deployed = _cli("hydromj.deploy", [*overrides, "deploy.mode=lockstep", f"outdir={tmp_path / 'd'}"], tmp_path)
    assert deployed.returncode == 0, deployed.stderr
    trained = _cli("hydromj.train", [*overrides, f"outdir={tmp_path / 't'}"], tmp_path)
    assert trained.returncode == 0, trained.stderr
    d = json.loads((tmp_path / "d" / "metrics.json").read_text())
    t = json.loads((tmp_path / "t" / "metrics.json").read_text())
    assert d["phases"] == t["phases"]
    for key in ("runaway", "runaway_time_s", "reinits", "nonfinite_resets", "comm_timeouts"):
        assert d[key] == t[key], key
    assert d["deploy"]["events"] == []
    for learner in d["deploy"]["learners"]:
        assert learner["messages_missing_in_lockstep"] == 0
        assert learner["step_p99_s"] < 0.1


def _pair(mode: str, net=(0.0, 0.0, 0.0), seed: int = 0):
    """Two NetworkChannels on loopback sockets (ram 0 sends over ``net``, ram 1 over a clean link)."""
    base = CommChannel(1, 2, period_instants=1, drop_prob=0.0, seed=0, gamma=0.025, cap=0.5, timeout_instants=25)
    ends = [Endpoint("127.0.0.1"), Endpoint("127.0.0.1")]
    clock = time.monotonic
    channels = [
        NetworkChannel(
            base
            if r == 0
            else CommChannel(1, 2, period_instants=1, drop_prob=0.0, seed=0, gamma=0.025, cap=0.5, timeout_instants=25),
            ram=r,
            endpoint=ends[r],
            peers={1 - r: ends[1 - r].address},
            mode=mode,
            net=net if r == 0 else (0.0, 0.0, 0.0),
            clock=clock,
            period_s=0.01,
            wait_s=0.5,
            seed=seed,
            inbox=deque(),
        )
        for r in range(2)
    ]
    return channels, ends


def _lockstep_round(channels, k: int, errors: np.ndarray) -> None:
    # Each ram sends first (as separate processes do), then waits for the other's message of instant k.
    for ch in channels:
        ch._now = k
        ch._send(k, np.ascontiguousarray(errors[:, ch.ram]))
    for ch in channels:
        ch._wait_for(k)
        ch._deliver(k)


def test_lockstep_loss_is_never_taken_and_delay_arrives_on_its_instant():
    lossy, ends = _pair("lockstep", net=(0.3, 0.0, 0.0), seed=4)
    for k in range(200):
        _lockstep_round(lossy, k, np.array([[float(k), -float(k)]]))
        held = lossy[1].received_seq[0, 1, 0]
        assert lossy[1].received[0, 1, 0] == held  # ram 1's copy of ram 0 is the message of instant `held`
        assert lossy[0].received_seq[0, 0, 1] == k  # the clean direction: every message, on time
    assert 40 <= lossy[0].lost_sent <= 80 and lossy[1].missing == 0  # ~30 % of 200 lost, nobody waited for them
    assert lossy[1].delivered == 200 - lossy[0].lost_sent
    delayed, ends2 = _pair("lockstep", net=(0.0, 0.03, 0.0))
    for k in range(20):
        _lockstep_round(delayed, k, np.array([[float(k), 0.0]]))
        assert delayed[1].received_seq[0, 1, 0] == (k - 3 if k >= 3 else -1)
    for e in ends + ends2:
        e.close()


def test_a_packet_from_elsewhere_is_dropped_not_parsed():
    assert Packet.decode(b"garbage") is None
    assert Packet.decode(b"HMJ1" + bytes(40)) is None  # kind 0 does not exist
    p = Packet("act", 2, seq=7, sent_s=1.5, values=np.array([1.0, -2.0]))
    q = Packet.decode(p.encode())
    assert (q.kind, q.sender, q.seq, q.sent_s) == ("act", 2, 7, 1.5)
    assert_array_equal(q.values, [1.0, -2.0])
    assert Packet.decode(p.encode()[:-3]) is None  # a truncated payload
    lost = Packet.decode(Packet("msg", 1, flags=LOST, values=np.zeros(1)).encode())
    assert lost.flags & LOST


def _start_deploy(tmp_path: Path, *extra: str) -> subprocess.Popen:
    """A lock-step deployment whose learning phase (t = 10-70 s) outlasts what :func:`_wait_for_learning` waits
    however fast the machine: lock-step runs unpaced, 12 simulated seconds a second on an idle 2-core machine."""
    args = [
        "task=sine",
        "comm=true",
        "task.learn_s=60",
        "task.exploit_s=5",
        "deploy.mode=lockstep",
        f"outdir={tmp_path / 'd'}",
        *extra,
    ]
    return subprocess.Popen(
        [sys.executable, "-m", "hydromj.deploy", *args],
        cwd=tmp_path,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for_learning(proc: subprocess.Popen, lines: list[str]) -> list[int]:
    import threading

    threading.Thread(target=lambda: lines.extend(iter(proc.stderr.readline, "")), daemon=True).start()
    deadline = time.time() + 180
    while time.time() < deadline and not any("corrections start" in line for line in lines):
        time.sleep(0.05)
    learners = _children(proc.pid)
    assert len(learners) == 2, lines
    time.sleep(0.3)  # some learning: a few simulated seconds at most, well inside the 60 s of it
    assert proc.poll() is None, "the run ended before the test could interrupt it"
    return learners


def test_killing_a_learner_holds_its_ram_and_the_run_finishes(tmp_path):
    proc = _start_deploy(tmp_path)
    lines: list[str] = []
    learners = _wait_for_learning(proc, lines)
    os.kill(learners[1], signal.SIGKILL)
    out = proc.stdout.read()
    proc.wait(timeout=300)
    assert proc.returncode == 0, "".join(lines)
    metrics = json.loads((tmp_path / "d" / "metrics.json").read_text())
    events = metrics["deploy"]["events"]
    assert [e["kind"] for e in events] == ["learner_lost"] and events[0]["ram"] == 2
    assert 10.0 <= events[0]["t_s"] < 70.0
    assert metrics["comm_timeouts"] > 0  # ram 1 noticed its neighbour's silence
    assert "learner_lost ram 2" in out
    assert [s["ram"] for s in metrics["deploy"]["learners"]] == [1]
    from mcap.reader import make_reader

    with open(tmp_path / "d" / "recording.mcap", "rb") as f:
        ram2 = [json.loads(m.data) for _, c, m in make_reader(f).iter_messages() if c.topic == "/trial0/ram2"]
    after = [m["correction_m"] for m in ram2 if m["t_s"] > events[0]["t_s"] + 0.02]
    before = [m["correction_m"] for m in ram2 if 10.0 < m["t_s"] < events[0]["t_s"] - 0.02]
    assert after and all(dx == 0.0 for dx in after)  # held on P control
    assert any(dx != 0.0 for dx in before)


def test_killing_the_physics_ends_the_learners(tmp_path):
    proc = _start_deploy(tmp_path, "deploy.timeout_s=1.0")
    learners = _wait_for_learning(proc, [])
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    deadline = time.time() + 20
    while time.time() < deadline and any(_alive(p) for p in learners):
        time.sleep(0.1)
    assert not any(_alive(p) for p in learners), "learners outlived the physics"
    assert not (tmp_path / "d" / "metrics.json").exists()


@pytest.mark.parametrize(
    "arg, key",
    [
        ("deploy.mode=fast", "deploy.mode=fast"),
        ("net.loss=1.5", "net.loss=1.5"),
        ("comm.drop_prob=0.1", "use net.loss"),
        ("agent=p_only", "agent=p_only"),
        ("net.delay_s=-1", "net.delay_s=-1"),
        ("deploy.port=70000", "deploy.port=70000"),
        ("deploy.max_correction_m=0", "deploy.max_correction_m=0"),
        ("deploy.max_correction_m=nan", "deploy.max_correction_m=nan"),
        ("deploy.key=", "deploy.key is empty"),
    ],
)
def test_bad_deploy_input_is_one_line(tmp_path, arg, key):
    proc = _cli("hydromj.deploy", ["task=sine", "comm=true", arg, f"outdir={tmp_path / 'd'}"], tmp_path, timeout=120)
    assert proc.returncode == 2
    assert key in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "d").exists()


# --- strangers, keys and the correction bound ---------------------------------------------------------------

SHORT = ["task=sine", "comm=true", "seed=3", "task.learn_s=2", "task.exploit_s=1", "trials=2"]
"""A short protocol (10 s baseline, 2 s learning, 1 s exploiting), 2 trials of the 2-ram rig."""
TRIALS, RAMS = 2, 2
SECRET = "correct horse battery staple"


def _free_ports(n: int) -> list[int]:
    """``n`` UDP ports free just now on loopback."""
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def _raw(kind: str, sender: int, body: bytes, seq: int = 0) -> bytes:
    return HEADER.pack(MAGIC, KINDS[kind], sender, 0, seq, 0.0, 0.0) + body


def _forgeries(k: int, key: bytes | None = None) -> list[bytes]:
    """Datagrams a stranger sends in round ``k``: malformed ones, and well-formed untagged ones that would
    steer a ram, also tagged with ``key`` (a wrong one) if given."""
    b = TRIALS
    well_formed = [
        Packet("hello", 1, info={"ram": 0, "token": "0" * 32, "address": ["127.0.0.1", 9]}),  # wrong token
        Packet("hello", 2, info={"ram": 1, "token": "\u00e9t\u00e9"}),  # a token that is not ASCII
        Packet("act", 1, seq=k, values=np.full(3 * b, np.nan)),
        Packet("act", 2, seq=k, values=np.concatenate([np.full(b, 0.5), np.zeros(2 * b)])),
        Packet("act", 1, seq=k + 1000, values=np.concatenate([np.full(b, 0.01), np.zeros(2 * b)])),
        Packet("sense", 0, seq=k, values=np.concatenate([[1.0, 1.0, 1.0], np.full(4 * b, 1e4)])),
        Packet("msg", 2, seq=k, values=np.full(b, 1e3)),
        Packet("msg", 1, seq=k, values=np.full(b, -1e3)),
        Packet("stop", 0),
        Packet(
            "start",
            0,
            info={"trials": b, "rams": 2, "max_force": [1.0, 1.0], "peers": {}, "mode": "lockstep", "token": "0" * 32},
        ),
        Packet("beat", 0),
    ]
    out = [p.encode() for p in well_formed] + ([p.encode(key) for p in well_formed] if key is not None else [])
    out += [
        _raw("hello", 1, b"[1, 2, 3]"),  # JSON, but a list
        _raw("hello", 2, b"[" * 5000 + b"]" * 5000),  # nested too deep to parse
        _raw("bye", 1, b"\xff\xfe"),  # not UTF-8
        _raw("act", 1, np.full(b, 0.5).tobytes(), seq=k),  # short payload
        _raw("act", 2, b"12345"),  # not a whole number of values
        _raw("sense", 0, np.zeros(3).tobytes(), seq=k),  # short readings
        b"garbage",
        MAGIC + os.urandom(40),
        os.urandom(300),
    ]
    return out


class Stranger:
    """A local socket that sends forged and malformed datagrams to ``targets`` every ``every_s`` until closed.

    Args:
      targets: the addresses it sends to (the physics and the learners).
      key: also send the well-formed forgeries tagged with this (wrong) key.
    """

    def __init__(self, targets: list[tuple[str, int]], key: bytes | None = None, every_s: float = 0.02) -> None:
        self.targets, self.key, self.every_s = targets, key, every_s
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sent = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        k = 0
        while not self._stop.wait(self.every_s):
            for data in _forgeries(k, self.key):
                for target in self.targets:
                    try:
                        self.sock.sendto(data, target)
                        self.sent += 1
                    except OSError:  # nobody bound there yet
                        pass
            k += 1

    def __enter__(self) -> Stranger:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        self.sock.close()


@pytest.fixture(scope="module")
def in_process(tmp_path_factory) -> dict:
    """metrics.json of ``hydromj.train`` with :data:`SHORT`."""
    out = tmp_path_factory.mktemp("train")
    trained = _cli("hydromj.train", [*SHORT, f"outdir={out / 't'}"], out)
    assert trained.returncode == 0, trained.stderr
    return json.loads((out / "t" / "metrics.json").read_text())


def _assert_same_metrics(d: dict, t: dict) -> None:
    assert d["phases"] == t["phases"]
    for key in ("runaway", "runaway_time_s", "reinits", "nonfinite_resets", "comm_timeouts", "interventions"):
        assert d.get(key) == t.get(key), key
    assert d["deploy"]["events"] == []


def _deploy_beside_a_stranger(
    tmp_path: Path, extra: list[str], key: bytes | None = None, env: dict[str, str] | None = None
) -> tuple[dict, Stranger]:
    """A lock-step :data:`SHORT` run on fixed ports while a :class:`Stranger` sends to all three of them."""
    ports = _free_ports(3)
    targets = [("127.0.0.1", p) for p in ports]
    with Stranger(targets, key=key) as stranger:
        deployed = _cli(
            "hydromj.deploy",
            [
                *SHORT,
                "deploy.mode=lockstep",
                f"deploy.port={ports[0]}",
                f"deploy.learner_ports=[{ports[1]},{ports[2]}]",
                *extra,
                f"outdir={tmp_path / 'd'}",
            ],
            tmp_path,
            timeout=300,
            env=env,
        )
    assert deployed.returncode == 0, deployed.stderr
    assert stranger.sent > 1000
    return json.loads((tmp_path / "d" / "metrics.json").read_text()), stranger


def test_strangers_datagrams_are_dropped_counted_and_change_nothing(tmp_path, in_process):
    d, _ = _deploy_beside_a_stranger(tmp_path, [])
    _assert_same_metrics(d, in_process)
    rejected = d["deploy"]["rejected_datagrams"]
    assert set(rejected) == {"physics", "learner1", "learner2"}
    assert all(n > 100 for n in rejected.values()), rejected  # each role got (and dropped) the stranger's flood
    assert [s["rejected_datagrams"] for s in d["deploy"]["learners"]] == [rejected["learner1"], rejected["learner2"]]
    assert d["deploy"]["refused_corrections"] == {"learner1": 0, "learner2": 0}  # the forged acts never got that far


@pytest.mark.parametrize("where", ["config", "env"])
def test_with_a_key_untagged_and_wrongly_tagged_datagrams_are_dropped(tmp_path, in_process, where):
    wrong = run_key("not the key", "0" * 32)
    extra, env = ([f"deploy.key='{SECRET}'"], None) if where == "config" else ([], {KEY_ENV: SECRET})
    d, _ = _deploy_beside_a_stranger(tmp_path, extra, key=wrong, env=env)
    _assert_same_metrics(d, in_process)
    assert all(n > 100 for n in d["deploy"]["rejected_datagrams"].values()), d["deploy"]["rejected_datagrams"]
    for name in ("metrics.json", "config.yaml"):
        assert SECRET not in (tmp_path / "d" / name).read_text(), name
    shown = d["config"]["deploy"]["key"]
    assert shown == ("***" if where == "config" else None)


def test_learners_get_the_token_and_key_in_their_environment_not_on_their_command_line(monkeypatch, tmp_path):
    from omegaconf import OmegaConf

    from hydromj.deploy import physics

    started: list[tuple[list[str], dict[str, str]]] = []
    monkeypatch.setattr(subprocess, "Popen", lambda args, env: started.append((args, env)))
    cfg = OmegaConf.create({"deploy": {"learner_ports": [], "learner_host": "127.0.0.1"}})
    physics._spawn(cfg, SimpleNamespace(address=("127.0.0.1", 5)), tmp_path / "c.yaml", RAMS, "ab" * 16, SECRET)
    assert len(started) == RAMS
    for args, env in started:
        assert env[TOKEN_ENV] == "ab" * 16 and env[KEY_ENV] == SECRET
        assert not any(SECRET in a or "ab" * 16 in a for a in args), args
    started.clear()
    monkeypatch.setenv(KEY_ENV, "another")
    physics._spawn(cfg, SimpleNamespace(address=("127.0.0.1", 5)), tmp_path / "c.yaml", RAMS, "ab" * 16, None)
    assert all(KEY_ENV not in env for _, env in started)  # no key for this run: none handed on
    shown = physics.redacted(OmegaConf.create({"deploy": {"key": SECRET}, "seed": 1}))
    assert shown.deploy.key == "***" and shown.seed == 1
    assert SECRET not in OmegaConf.to_yaml(shown)


def test_tags_round_trip_and_a_flipped_bit_or_a_missing_tag_fails():
    key = run_key(SECRET, "ab" * 16)
    for p in (
        Packet("act", 2, seq=7, sent_s=1.5, values=np.array([1.0, -2.0, 3.0])),
        Packet("hello", 1, info={"ram": 0, "token": "ab" * 16}),
    ):
        data = p.encode(key)
        assert len(data) == len(p.encode()) + TAG_BYTES
        q = Packet.decode(data, key)
        assert q is not None
        assert (q.kind, q.sender, q.seq, q.sent_s, q.info) == (p.kind, p.sender, p.seq, p.sent_s, p.info)
        for i in range(0, len(data), 3):  # a flipped bit anywhere: header, payload or tag
            bad = bytearray(data)
            bad[i] ^= 0x10
            assert Packet.decode(bytes(bad), key) is None, i
        assert Packet.decode(p.encode(), key) is None  # no tag
        assert Packet.decode(data[:-1], key) is None  # a truncated tag
        assert Packet.decode(p.encode(run_key("other", "ab" * 16)), key) is None  # another key
        assert Packet.decode(b"", key) is None
    assert run_key(None, "ab") is None and run_key("", "ab") is None


def test_decoding_what_is_not_a_json_object_gives_none():
    assert Packet.decode(_raw("hello", 1, b"[1, 2]")) is None
    assert Packet.decode(_raw("start", 0, b'"a string"')) is None
    assert Packet.decode(_raw("bye", 1, b"[" * 100000 + b"]" * 100000)) is None  # deeper than the parser goes
    assert Packet.decode(_raw("ready", 1, b"\xff")) is None
    assert Packet.decode(_raw("hello", 1, b'{"ram": 0}')).info == {"ram": 0}


def test_the_gate_admits_only_its_peers_expected_datagrams():
    token, peer, stranger = "ab" * 16, ("127.0.0.1", 4000), ("127.0.0.1", 4001)
    for key in (None, run_key(SECRET, token)):
        gate = Gate(token, key, physics_expects(RAMS, TRIALS, running=False))

        def admit(packet: Packet, address=peer, tagged: bool = True):
            return gate.admit(packet.encode(key if tagged else None), address)

        hello = Packet("hello", 1, info={"ram": 0, "token": token})
        assert admit(Packet("ping", 1)) is None  # nobody is pinned yet
        assert admit(Packet("hello", 1, info={"ram": 0, "token": "cd" * 16})) is None  # wrong token
        assert admit(Packet("hello", 1, info={"ram": 0})) is None  # no token
        assert admit(Packet("hello", 1, info={"ram": 0, "token": "\u00e9"})) is None  # not ASCII
        assert admit(Packet("hello", 1, info={"ram": "0", "token": token})) is None  # a field of the wrong type
        assert admit(Packet("hello", 3, info={"ram": 2, "token": token})) is None  # no such learner
        assert gate.peers == {}
        assert admit(hello) is not None and gate.peers == {1: peer}
        assert admit(hello, address=stranger) is None  # the right token, but sender 1 lives elsewhere
        assert admit(Packet("ping", 1, seq=0)) is not None
        assert admit(Packet("ping", 1, seq=0)) is None  # a replay
        assert admit(Packet("ping", 1, seq=1), address=stranger) is None
        assert admit(Packet("act", 1, values=np.zeros(3 * TRIALS))) is None  # not during the start
        rejected = gate.rejected
        assert rejected == 10
        if key is not None:
            assert admit(Packet("ping", 1, seq=5), tagged=False) is None  # from the pinned address, untagged
            forged = bytearray(Packet("ping", 1, seq=6).encode(key))
            forged[-1] ^= 1
            assert gate.admit(bytes(forged), peer) is None  # from the pinned address, a wrong tag
            assert gate.rejected == rejected + 2
            assert admit(Packet("ping", 1, seq=7)) is not None
        gate.expect = physics_expects(RAMS, TRIALS, running=True)
        gate.ceiling = 3
        act = np.zeros(3 * TRIALS)
        assert admit(Packet("act", 1, seq=3, values=act)) is not None
        assert admit(Packet("act", 1, seq=2, values=act)) is None  # older than the last one taken
        assert admit(Packet("act", 1, seq=4, values=act)) is None  # an instant not yet sent
        gate.ceiling = 4
        assert admit(Packet("act", 1, seq=4, values=act[:-1])) is None  # short
        assert admit(Packet("act", 1, seq=4, values=np.zeros(3 * TRIALS + 1))) is None  # long
        assert admit(Packet("act", 1, seq=4, info={"dx": 0.0})) is None  # JSON where values are due
        assert admit(Packet("bye", 1, info={"ram": 1})) is None  # fields missing
        assert admit(Packet("act", 1, seq=4, values=act)) is not None
        assert admit(Packet("bye", 1, info={"ram": 1, "comm_timeouts": [0, 0], "rejected_datagrams": 0})) is not None
    learner = Gate(token, None, learner_expects(0, running=False))
    assert learner.admit(Packet("start", 0, info={"token": token}).encode(), peer) is None  # fields missing
    start = {"trials": TRIALS, "rams": RAMS, "max_force": [1.0, 1.0], "peers": {}, "mode": "lockstep", "token": token}
    assert learner.admit(Packet("start", 0, info=start).encode(), peer) is not None and learner.peers == {0: peer}
    learner.peers[2] = stranger
    learner.expect = learner_expects(0, RAMS, TRIALS, running=True)
    assert learner.admit(Packet("msg", 2, seq=0, values=np.zeros(TRIALS)).encode(), stranger) is not None
    assert learner.admit(Packet("msg", 2, seq=1, values=np.zeros(TRIALS)).encode(), peer) is None  # not from ram 2
    assert learner.admit(Packet("sense", 0, seq=0, values=np.zeros(1 + RAMS + 4 * TRIALS)).encode(), stranger) is None
    assert learner.admit(Packet("sense", 0, seq=0, values=np.zeros(1 + RAMS + 4 * TRIALS)).encode(), peer) is not None
    assert learner.rejected == 3


def _remote(max_correction_m: float) -> RemoteLearners:
    from omegaconf import OmegaConf

    cfg = OmegaConf.create(
        {"deploy": {"mode": "lockstep", "timeout_s": 1.0, "act_budget_s": 0.008, "max_correction_m": max_correction_m}}
    )
    return RemoteLearners(cfg, SimpleNamespace(n_rigs=3, n_rams=2), None, [], [], time.monotonic, None)


def test_corrections_beyond_the_bound_or_non_finite_are_refused():
    remote = _remote(0.05)
    counts = np.zeros(6)
    remote._take(Packet("act", 1, values=np.concatenate([[0.01, -0.05, 0.02], counts])), 0)
    assert_array_equal(remote.dx[:, 0], [0.01, -0.05, 0.02])
    remote._take(Packet("act", 1, values=np.concatenate([[np.nan, 0.5, -0.03], counts])), 0)
    assert_array_equal(remote.dx[:, 0], [0.01, -0.05, -0.03])  # the refused ones hold their last valid value
    remote._take(Packet("act", 2, values=np.concatenate([[np.inf, -np.inf, -0.0500001], counts])), 1)
    assert_array_equal(remote.dx[:, 1], [0.0, 0.0, 0.0])
    assert_array_equal(remote.refused, [2, 3])


# --- real time -----------------------------------------------------------------------------------------------


class FakePhysics:
    """Stands in for the physics' socket: answers each ping with a pong stamped on a clock ``offset_s`` ahead,
    ``delays[k] = (there, back)`` [s] of fake time after/before the ping/pong (None: the ping is lost)."""

    def __init__(self, offset_s: float, delays: list[tuple[float, float] | None]) -> None:
        self.t, self.offset_s, self.delays, self.pong = 50.0, offset_s, delays, None

    def clock(self) -> float:
        return self.t

    def send(self, packet: Packet, address) -> None:  # noqa: ARG002
        if self.delays[packet.seq] is None:
            return
        there, back = self.delays[packet.seq]
        self.t += there
        self.pong = Packet("pong", 0, seq=packet.seq, sent_s=packet.sent_s, deliver=self.t + self.offset_s)
        self.t += back

    def receive(self, timeout_s: float):
        packet, self.pong = self.pong, None
        if packet is None:
            self.t += timeout_s
        return packet, ("127.0.0.1", 1)


def test_the_clock_offset_is_within_half_the_round_trip_of_the_truth():
    delays = [(0.004, 0.001), None, (0.0005, 0.0015), (0.003, 0.003), (0.0001, 0.004), (0.002, 0.0007)]
    fake = FakePhysics(-123.25, delays)
    offset, round_trip = clock_offset(fake, ("127.0.0.1", 1), ram=0, rounds=len(delays), clock=fake.clock)
    assert round_trip == pytest.approx(0.002)  # the shortest round trip (the lost ping gives none)
    assert abs(offset - -123.25) <= 0.5 * round_trip
    assert offset == pytest.approx(-123.25 - 0.0005, abs=1e-9)  # stamped 0.5 ms before the round trip's midpoint
    lost = FakePhysics(1.0, [None] * 3)
    assert clock_offset(lost, ("127.0.0.1", 1), ram=0, rounds=3, wait_s=0.1, clock=lost.clock) == (0.0, None)


def test_realtime_reports_round_trips_late_corrections_and_the_bound(tmp_path):
    """Learner 2 sleeps 6 ms before each correction (the test hook) against a 4 ms budget: its corrections
    are all late, learner 1's mostly on time. A bound of 2 mm refuses the SRV corrections beyond it."""
    args = [
        *SHORT,
        "task.baseline_s=1",
        "deploy.mode=realtime",
        "deploy.act_budget_s=0.004",
        "deploy.message_wait_s=0.001",
        "deploy.max_correction_m=0.002",
        f"outdir={tmp_path / 'd'}",
    ]
    deployed = _cli("hydromj.deploy", args, tmp_path, timeout=300, env={ACT_DELAY_ENV: "0,0.006"})
    assert deployed.returncode == 0, deployed.stderr
    m = json.loads((tmp_path / "d" / "metrics.json").read_text())
    d = m["deploy"]
    for values in m["phases"].values():
        for v in values.values():
            assert all(math.isfinite(x) for x in np.ravel(v)), values
    assert d["mode"] == "realtime" and d["events"] == []
    assert 0 < d["round_trip_p50_s"] <= d["round_trip_p99_s"]  # learner 1's
    instants = 300  # 3 s of learning and exploiting at 100 Hz
    assert d["late_corrections"] > instants // 3  # learner 2's
    assert isinstance(d["realtime_overruns"], int)
    steps = {s["ram"]: s for s in d["learners"]}
    assert steps[2]["step_p50_s"] >= 0.006  # the hook took effect
    # Both learners read the physics clock off the same machine clock: their offsets agree within their bounds.
    a, b = d["handshake"]
    assert abs(a["clock_offset_s"] - b["clock_offset_s"]) <= 0.5 * (a["clock_round_trip_s"] + b["clock_round_trip_s"])
    refused = d["refused_corrections"]
    assert refused["learner1"] + refused["learner2"] > 0
    from mcap.reader import make_reader

    with open(tmp_path / "d" / "recording.mcap", "rb") as f:
        dx = [
            json.loads(msg.data)["correction_m"]
            for _, c, msg in make_reader(f).iter_messages()
            if c.topic in ("/trial0/ram1", "/trial0/ram2")
        ]
    assert dx and max(abs(x) for x in dx) <= 0.002 and max(abs(x) for x in dx) > 0.0


def test_the_learner_reads_the_physics_clock_within_half_the_round_trip():
    """The estimated offset applied to the learner's own clock reads the physics' clock (123.25 s behind it)."""
    delays = [(0.004, 0.001), (0.0005, 0.0015), (0.003, 0.003)]
    fake = FakePhysics(-123.25, delays)
    offset, round_trip = clock_offset(fake, ("127.0.0.1", 1), ram=0, rounds=len(delays), clock=fake.clock)
    clock = physics_clock(offset, fake.clock)
    for _ in range(3):
        fake.t += 1.7  # time goes on: the reading follows it
        assert abs(clock() - (fake.t - 123.25)) <= 0.5 * round_trip


def test_another_runs_datagrams_fail_under_the_same_user_key():
    """The tag key is the run's (user key and token): a datagram of another run with the same key does not verify."""
    p = Packet("act", 2, seq=7, sent_s=1.5, values=np.linspace(-1.0, 1.0, 3 * TRIALS))
    this_run, other_run = run_key(SECRET, "ab" * 16), run_key(SECRET, "cd" * 16)
    assert Packet.decode(p.encode(this_run), this_run) is not None
    assert Packet.decode(p.encode(other_run), this_run) is None
    gate = Gate("ab" * 16, this_run, physics_expects(RAMS, TRIALS, running=True), peers={2: ("127.0.0.1", 4000)})
    assert gate.admit(p.encode(other_run), ("127.0.0.1", 4000)) is None and gate.rejected == 1
    assert gate.admit(p.encode(this_run), ("127.0.0.1", 4000)) is not None  # the same datagram of this run


def test_a_lockstep_learner_stops_waiting_for_a_peer_the_physics_found_lost():
    """Ram 1 waits (up to 0.5 s) for ram 0's message of an instant that never comes; the physics' heartbeat
    saying ram 0 is lost ends the wait at once, and the message is not counted missing (nobody waits for it)."""
    channels, ends = _pair("lockstep")
    physics = Endpoint("127.0.0.1")
    waiting = channels[1]
    waiting._now = 0
    threading.Timer(0.05, lambda: physics.send(Packet("beat", 0, values=np.array([0.0, 1.0])), ends[1].address)).start()
    started = time.monotonic()
    waiting._wait_for(0)
    assert time.monotonic() - started < 0.3 and waiting.missing == 0
    assert list(waiting.alive) == [False, True]
    assert [p.kind for p in waiting.inbox] == ["beat"]  # the learner's loop still sees the physics is alive
    for e in [*ends, physics]:
        e.close()
