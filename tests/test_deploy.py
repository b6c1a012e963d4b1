"""Decentralised deployment (``python -m hydromj.deploy``): one physics process, one learner process per ram, UDP.

* Lock step with no loss computes what one process computes: the metrics of
  ``hydromj.train`` with the same overrides, exactly.
* The channel over the wire: lost messages are never taken, delayed ones are
  taken at their arrival instant, in sequence order.
* Killing a learner: the run finishes, its ram holds on P control, the others
  time out its messages, the event is in the metrics. Killing the physics:
  the learners stop by themselves.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import deque
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from hydromj.agents.comm import CommChannel
from hydromj.deploy.learner import NetworkChannel
from hydromj.deploy.wire import LOST, Endpoint, Packet

REPO = Path(__file__).resolve().parents[1]


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONSTARTUP"}
    return env | {"MPLBACKEND": "Agg", "PYTHONPATH": str(REPO)}


def _cli(module: str, args: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=_env())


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
@pytest.mark.parametrize("overrides", [
    ["task=sine", "comm=true", "seed=5"],  # the acceptance command: the whole protocol
    ["rig=chain", "rig.n_rams=3", "task=sine", "comm=true", "seed=2", "task.learn_s=5", "task.exploit_s=2",
     "trials=3", "comm.topology=neighbours"],
])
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
    channels = [NetworkChannel(base if r == 0 else CommChannel(1, 2, period_instants=1, drop_prob=0.0, seed=0,
                                                              gamma=0.025, cap=0.5, timeout_instants=25),
                               ram=r, endpoint=ends[r], peers={1 - r: ends[1 - r].address}, mode=mode,
                               net=net if r == 0 else (0.0, 0.0, 0.0), clock=clock, period_s=0.01, wait_s=0.5,
                               seed=seed, inbox=deque())
                for r in range(2)]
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
    args = ["task=sine", "comm=true", "task.learn_s=20", "task.exploit_s=5", "deploy.mode=lockstep",
            f"outdir={tmp_path / 'd'}", *extra]
    return subprocess.Popen([sys.executable, "-m", "hydromj.deploy", *args], cwd=tmp_path, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_learning(proc: subprocess.Popen, lines: list[str]) -> list[int]:
    import threading

    threading.Thread(target=lambda: lines.extend(iter(proc.stderr.readline, "")), daemon=True).start()
    deadline = time.time() + 180
    while time.time() < deadline and not any("corrections start" in line for line in lines):
        time.sleep(0.05)
    learners = _children(proc.pid)
    assert len(learners) == 2, lines
    time.sleep(3.0)  # some learning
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
    assert 10.0 <= events[0]["t_s"] < 40.0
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


@pytest.mark.parametrize("arg, key", [("deploy.mode=fast", "deploy.mode=fast"), ("net.loss=1.5", "net.loss=1.5"),
                                      ("comm.drop_prob=0.1", "use net.loss"), ("agent=p_only", "agent=p_only"),
                                      ("net.delay_s=-1", "net.delay_s=-1"), ("deploy.port=70000", "deploy.port=70000")])
def test_bad_deploy_input_is_one_line(tmp_path, arg, key):
    proc = _cli("hydromj.deploy", ["task=sine", "comm=true", arg, f"outdir={tmp_path / 'd'}"], tmp_path, timeout=120)
    assert proc.returncode == 2
    assert key in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "d").exists()
