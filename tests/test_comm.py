"""Communication (paper Sec. 4.3): what is sent, when, what a lost message leaves, and the penalties."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hydromj import config
from hydromj.agents.comm import CommChannel
from hydromj.agents.reward import ideal_corrections, penalty_from_trajectory_errors, penalty_n, reward
from hydromj.learning import Coordination

GAMMA, CAP = 0.025, 0.5


def _eq14_15(e1, e2, dx1, dx2):
    """Penalties of Eqs. 14-15 from position trajectory errors e_i = x_i^d - x_i and corrections [mm]."""
    p1 = min(GAMMA * abs((e1 - e2) - (dx1 + dx2)), CAP)
    p2 = min(GAMMA * abs((e2 - e1) - (dx1 + dx2)), CAP)
    return p1, p2


@pytest.mark.parametrize("case", range(6))
def test_coordination_reinforcement_is_r_minus_the_eq_14_15_penalty(case):
    """Messages every instant: each ram's r_i = r(F) - p_i with p_i of Eqs. 14-15, inputs in metres."""
    rng = np.random.default_rng(case)
    cfg = config.compose(["task=sine", "comm=true"])
    coord = Coordination(cfg, 1)
    for _ in range(3):
        e = rng.normal(0.0, 4e-3, size=(1, 2))  # trajectory errors [m]
        dx = rng.normal(0.0, 3e-3, size=(1, 2))  # corrections [m]
        force = np.full((1, 2), rng.normal(0.0, 20.0))
        r_i, terms = coord.reinforcement(force, e, dx)
        p1, p2 = _eq14_15(*(1e3 * e[0]), *(1e3 * dx[0]))
        r = 1.0 - np.sqrt(min(abs(force[0, 0]) / 100.0, 1.0))
        assert_allclose(terms["penalty"][0], [p1, p2], rtol=1e-12, atol=1e-15)
        assert_allclose(terms["force_reward"][0], [r, r], rtol=1e-12)
        assert_allclose(r_i[0], [r - p1, r - p2], rtol=1e-12, atol=1e-15)


def test_without_communication_there_is_no_penalty():
    coord = Coordination(config.compose(["task=sine", "comm=false"]), 2)
    r_i, terms = coord.reinforcement(np.full((2, 2), 7.0), np.full((2, 2), 0.01), np.full((2, 2), -0.02))
    assert np.all(terms["penalty"] == 0.0)
    assert_allclose(r_i, reward(np.full((2, 2), 7.0), shape="sqrt", max_force=100.0))


def test_message_period_is_a_time():
    """comm.period_s = 0.05 s is 4 instants at 80 Hz (the twin) and 5 at 100 Hz."""
    for overrides, period in ((["rig=experimental", "task=sine_rig"], 4), (["task=sine"], 5)):
        coord = Coordination(config.compose([*overrides, "comm=true", "comm.period_s=0.05"]), 1)
        seen = []
        for k in range(12):
            e = np.array([[1e-3 * (k + 1), -1e-3 * (k + 1)]])
            coord.reinforcement(np.zeros((1, 2)), e, np.zeros((1, 2)))
            seen.append(coord.last_message_mm()[0, 0, 0])
        # Ram 1 holds ram 2's error from the last sending instant (k = 0, period, 2 period, ...).
        expected = [-(period * (k // period) + 1.0) for k in range(12)]
        assert_allclose(seen, expected)


def test_a_lost_message_leaves_the_last_one_received():
    """Each instant every receiver holds either the newest message or exactly its previous copy."""
    n, steps = 50, 40
    ch = CommChannel(n, period_instants=1, drop_prob=0.4, seed=3, gamma=GAMMA, cap=CAP)
    previous = ch.from_others()[..., 0]
    fresh_total = kept_total = 0
    for k in range(steps):
        errors = np.stack([np.full(n, 100.0 + k), np.full(n, -100.0 - k)], axis=1)
        ch.exchange(k, errors)
        now = ch.from_others()[..., 0]
        fresh = now == errors[:, ::-1]
        kept = now == previous
        assert np.all(fresh | kept)
        fresh_total += fresh.sum()
        kept_total += (kept & ~fresh).sum()
        previous = now
    assert_allclose(fresh_total / (n * 2 * steps), 0.6, atol=0.05)
    assert kept_total > 0
    assert ch.delivered == fresh_total and ch.sent == 2 * n * steps


def test_drops_follow_the_global_trial_index():
    """Trial i loses the same messages whatever batch it runs in (studies cut trials into blocks)."""

    def history(n, offset):
        ch = CommChannel(n, period_instants=1, drop_prob=0.5, seed=9, trial_offset=offset, gamma=GAMMA, cap=CAP)
        out = []
        for k in range(30):
            ch.exchange(k, np.stack([np.full(n, k + 1.0), np.full(n, -(k + 1.0))], axis=1))
            out.append(ch.from_others()[..., 0])
        return np.stack(out, axis=1)  # (B, T, 2)

    whole = history(6, 0)
    assert_allclose(history(2, 3), whole[3:5])
    assert not np.allclose(whole[0], whole[1]), "trials draw their own losses"


def test_n_ram_penalty_is_eqs_14_15_for_two_rams():
    rng = np.random.default_rng(3)
    e, dx = rng.normal(0, 20, size=(2, 1000, 2))
    p = penalty_from_trajectory_errors(e, dx, gamma=GAMMA, cap=CAP)
    expected = np.array([_eq14_15(*e_row, *dx_row) for e_row, dx_row in zip(e, dx)])
    assert_allclose(p, expected, rtol=1e-12, atol=1e-15)
    assert (p == CAP).any() and (p < CAP).any(), "the example hits the cap and stays below it"


@pytest.mark.parametrize("n", [2, 3, 5])
def test_local_penalty_equals_the_definition(n):
    """What each ram computes from its own e^_i, dx_i and the messages e^_j equals the definition of
    p_i from every ram's trajectory error and correction (Eqs. 16-17 vs 14-15, for N rams)."""
    rng = np.random.default_rng(n)
    e, dx = rng.normal(0, 8, size=(2, 200, n))
    e_hat = e + dx
    received = np.broadcast_to(e_hat[:, None, :], (200, n, n))
    heard = np.broadcast_to(~np.eye(n, dtype=bool), (200, n, n))
    local = penalty_n(e_hat, received, heard, dx, gamma=GAMMA, cap=CAP)
    assert_allclose(local, penalty_from_trajectory_errors(e, dx, gamma=GAMMA, cap=CAP), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("n", [2, 3, 4, 7])
def test_penalty_vanishes_at_the_minimum_norm_correction(n):
    """dx* = e^ - mean(e^): all trajectory errors equal (no internal force), sum of dx zero, every p_i = 0.

    And it is the smallest such correction: any other dx with equal errors is
    dx* plus a common shift c, of norm |dx*|^2 + N c^2.
    """
    rng = np.random.default_rng(10 + n)
    e_hat = rng.normal(0, 10, size=(50, n))
    dx = ideal_corrections(e_hat)
    e = e_hat - dx
    assert_allclose(e, e[:, :1].repeat(n, axis=1), atol=1e-12)
    assert_allclose(dx.sum(axis=1), 0.0, atol=1e-12)
    assert_allclose(penalty_from_trajectory_errors(e, dx, gamma=GAMMA, cap=CAP), 0.0, atol=1e-12)
    # For the same actuator errors, any other correction dx* + d is penalised ram by ram: p_i = gamma N |d_i|.
    delta = rng.uniform(-1.0, 1.0, size=dx.shape)
    other = dx + delta
    assert_allclose(
        penalty_from_trajectory_errors(e_hat - other, other, gamma=GAMMA, cap=CAP),
        GAMMA * n * np.abs(delta),
        rtol=1e-9,
        atol=1e-12,
    )
    shifted = dx + 0.7
    assert np.all(np.linalg.norm(shifted, axis=1) > np.linalg.norm(dx, axis=1))


def test_neighbour_topology_hears_only_adjacent_rams():
    ch = CommChannel(1, 4, period_instants=1, drop_prob=0.0, seed=0, gamma=GAMMA, cap=CAP, topology="neighbours")
    ch.exchange(0, np.array([[1.0, 2.0, 3.0, 4.0]]))
    assert ch.has_message[0].tolist() == [
        [False, True, False, False],
        [True, False, True, False],
        [False, True, False, True],
        [False, False, True, False],
    ]
    assert_allclose(ch.received[0], [[0, 2, 0, 0], [1, 0, 3, 0], [0, 2, 0, 4], [0, 0, 3, 0]])
    assert ch.sent == 6
