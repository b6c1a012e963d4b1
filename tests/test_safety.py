"""Safety rules (``learn.safety``): when they fire, what they restore, when they save."""

from __future__ import annotations

import numpy as np
import torch

from hydromj import config
from hydromj.agents.safety import SafetyRule
from hydromj.agents.srv import SRVSettings, SRVTeam
from hydromj.learning import LearningLoop

F_MAX = 100.0


def _team(n_trials=2, n_rams=2) -> SRVTeam:
    return SRVTeam(n_trials, n_rams, SRVSettings(hidden_control=3, hidden_estimator=3), seed=0)


def _set_w1(team: SRVTeam, value: float) -> None:
    with torch.no_grad():
        team.weights["w1"][:] = value


def _rollback(team, window=5, threshold=25.0) -> SafetyRule:
    return SafetyRule(
        "rollback",
        team,
        max_force=F_MAX,
        save_threshold=np.full(team.n_trials, threshold),
        window_instants=window,
        trigger_fraction=0.5,
    )


def _quiet(team, value=10.0):
    return np.full((team.n_trials, team.n_rams), value)


def test_rollback_restores_weights_saved_after_the_start():
    team = _team()
    rule = _rollback(team)
    _set_w1(team, 1.0)  # learned something
    for _ in range(5):  # a whole window below the P-only peak: keep these
        rule.after_update(_quiet(team))
    _set_w1(team, 7.0)  # then drifted
    trigger = rule.triggered(np.array([[60.0, 10.0], [10.0, 10.0]]))
    assert trigger.tolist() == [[True, False], [False, False]]
    rule.intervene(trigger)
    w1 = team.weights["w1"]
    assert torch.all(w1[0, 0] == 1.0), "restored to the weights saved after the good window, not the initial ones"
    assert torch.all(w1[0, 1] == 7.0) and torch.all(w1[1] == 7.0), "only the triggered ram is touched"
    assert rule.interventions.tolist() == [[1, 0], [0, 0]]


def test_a_window_above_the_threshold_is_not_kept():
    team = _team()
    initial = team.snapshot()
    rule = _rollback(team)
    _set_w1(team, 1.0)
    for k in range(5):
        f = _quiet(team)
        if k == 2:
            f[1, 0] = 30.0  # trial 1, ram 1 exceeded its 25 N threshold once
        rule.after_update(f)
    _set_w1(team, 7.0)
    rule.intervene(np.ones((2, 2), dtype=bool))
    assert torch.equal(team.weights["w1"][1, 0], initial["w1"][1, 0])
    assert torch.all(team.weights["w1"][0] == 1.0) and torch.all(team.weights["w1"][1, 1] == 1.0)


def test_nothing_is_kept_before_the_window_is_complete():
    team = _team()
    initial = team.snapshot()
    rule = _rollback(team, window=5)
    _set_w1(team, 1.0)
    for _ in range(4):
        rule.after_update(_quiet(team))
    rule.intervene(np.ones((2, 2), dtype=bool))
    assert torch.equal(team.weights["w1"], initial["w1"])


def test_a_restore_clears_the_window_of_the_restored_ram():
    """After a restore, the rest of the window judges the restored weights alone."""
    team = _team(1, 1)
    rule = _rollback(team, window=4)
    rule.after_update(np.array([[40.0]]))  # bad instant, above the 25 N threshold
    rule.intervene(rule.triggered(np.array([[60.0]])))  # restore
    _set_w1(team, 3.0)
    for _ in range(3):  # the window completes with good instants
        rule.after_update(np.array([[5.0]]))
    _set_w1(team, 9.0)
    rule.intervene(np.array([[True]]))
    assert torch.all(team.weights["w1"] == 3.0)


def test_thresholds():
    """reinit: |F| > F_max (paper Sec. 5.2.2: 'exceeded 100 N'); rollback: |F| >= fraction x F_max."""
    team = _team(1, 2)
    reinit = SafetyRule(
        "reinit", team, max_force=F_MAX, save_threshold=np.array([25.0]), window_instants=5, trigger_fraction=0.5
    )
    assert reinit.triggered(np.array([[100.0, -100.1]])).tolist() == [[False, True]]
    rollback = _rollback(team)
    assert rollback.triggered(np.array([[49.9, -50.0]])).tolist() == [[False, True]]
    none = SafetyRule(
        "none", team, max_force=F_MAX, save_threshold=np.array([25.0]), window_instants=5, trigger_fraction=0.5
    )
    assert not none.triggered(np.array([[1e6, -1e6]])).any()


def test_reinit_draws_fresh_weights_for_the_triggered_ram_only():
    team = _team(1, 2)
    before = team.snapshot()
    rule = SafetyRule(
        "reinit", team, max_force=F_MAX, save_threshold=np.array([25.0]), window_instants=5, trigger_fraction=0.5
    )
    rule.intervene(np.array([[False, True]]))
    assert torch.equal(team.weights["w0"][0, 0], before["w0"][0, 0])
    assert not torch.equal(team.weights["w0"][0, 1], before["w0"][0, 1])
    assert team.weights["w0"].abs().max() <= team.settings.init_range


def test_rollback_window_is_a_time_in_seconds():
    """learn.rollback_window_s is converted with the learning rate (80 Hz on the twin)."""
    cfg = config.compose(["rig=experimental", "task=sine_rig", "learn.safety=rollback", "learn.rollback_window_s=0.5"])
    agent = LearningLoop(cfg, 1, 2)
    agent.start(np.array([30.0]))
    assert agent.safety.window_instants == 40
    assert np.all(agent.safety.trigger_force == 0.5 * 100.0)
