"""The agent seam and the comparators, checked against closed forms and the paper's benchmark.

* The registry refuses unknown names, listing the known ones (library and CLI).
* ``p_only`` through the agent loop is exactly the ``learn=false`` benchmark.
* The oracle's correction is e - mean(e) (minimum norm with D dx = D e), and on
  the paper's rig it cancels nearly all of the internal force.
* The admittance law: the identified sensitivity dF_i/dx_i is -k, +k for the
  paper's two rams (a type-1 loop settles exactly at the shifted reference, so
  the spring law gives k delta) and 2k in magnitude for an inner ram of a chain;
  the filter is the exact discretisation of 1 / (tau s + 1).
* The safety rules guard any Recoverable agent, not only SRV.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hydromj import config
from hydromj.agents import get_spec, names, registry
from hydromj.agents.base import Agent, AgentContext, FixedAgent, Observation, Recoverable
from hydromj.agents.classical import AdmittanceAgent, OracleAgent, cell_sensitivity
from hydromj.agents.safety import SafetyRule
from hydromj.runner import run

SHORT = ["task=sine", "task.baseline_s=1", "task.learn_s=2", "task.exploit_s=2", "record.mcap=false"]
K_SIM = 3000.0


def _context(cfg, n_trials=1, n_rams=2, rig=None, agent=None):
    """The typed context the run loop would build for ``agent`` (default ``cfg.agent``): no config inside, the
    agent's own settings and callables."""
    from hydromj.runner import cell_response

    name = str(cfg.agent) if agent is None else agent

    return AgentContext(
        rig=rig,
        n_trials=n_trials,
        n_rams=n_rams,
        trial_offset=0,
        max_force=np.full(n_rams, 100.0),
        period_s=1.0 / float(cfg.learn.rate_hz),
        seed=int(cfg.seed),
        name=name,
        settings=config.agent_settings(cfg, get_spec(name)) if name in names() else None,
        respond=cell_response(cfg, rig) if rig is not None else None,
    )


def test_registry_refuses_unknown_names_and_lists_the_known():
    cfg = config.compose(SHORT)
    with pytest.raises(ValueError, match="agent=nope: allowed: p_only, admittance, oracle, srv, ppo, sac, ippo"):
        registry.load("nope", _context(cfg))
    with pytest.raises(config.ConfigError, match="agent=nope: allowed: p_only, admittance, oracle, srv"):
        config.compose([*SHORT, "agent=nope"])


def test_cli_refuses_a_bad_agent_with_exit_2(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "hydromj.train", *SHORT, "agent=pid"], capture_output=True, text=True, cwd=tmp_path
    )
    assert proc.returncode == 2
    assert "agent=pid: allowed: p_only, admittance, oracle, srv" in proc.stderr
    assert not any(tmp_path.iterdir())


def test_init_from_is_refused_for_agents_with_nothing_to_load(tmp_path):
    with pytest.raises(config.ConfigError, match="agent=oracle has nothing to load"):
        config.compose([*SHORT, "agent=oracle", f"init_from={tmp_path}"])
    with pytest.raises(config.ConfigError, match="agent=ppo needs a saved policy"):
        config.compose([*SHORT, "agent=ppo"])


def test_agents_satisfy_the_protocols():
    cfg = config.compose(SHORT)
    srv = registry.load("srv", _context(cfg))
    oracle = registry.load("oracle", _context(cfg, agent="oracle"))
    assert isinstance(srv, Agent) and isinstance(srv, Recoverable)
    assert isinstance(oracle, Agent) and not isinstance(oracle, Recoverable)


def test_p_only_agent_is_the_benchmark_exactly():
    benchmark = run(config.compose([*SHORT, "learn=false", "task.baseline_s=5"]), progress=False)
    agent = run(config.compose([*SHORT, "agent=p_only"]), progress=False)
    force = benchmark.trace["force"][:, 0, 0]
    assert np.array_equal(agent.trace["force"][:, 0, 0], force)
    assert agent.extra["reinits"].sum() == 0


def test_oracle_correction_is_the_minimum_norm_one():
    cfg = config.compose(SHORT)
    oracle = OracleAgent(_context(cfg, n_trials=2, n_rams=3))
    error = np.array([[1e-3, -2e-3, 4e-3], [0.0, 0.0, 3e-3]])
    correction = np.array([[1e-4, 0.0, -1e-4], [0.0, 2e-4, 0.0]])
    obs = Observation(
        force=np.zeros((2, 3)),
        previous_force=np.zeros((2, 3)),
        trajectory_error=error - correction,
        correction=correction,
    )
    dx = oracle.act(obs, explore=False)
    # D dx = D e for the difference operator D, and dx has no common mode (minimum norm).
    assert_allclose(np.diff(dx, axis=1), np.diff(error, axis=1), atol=1e-15)
    assert_allclose(dx.sum(axis=1), 0.0, atol=1e-15)


def test_oracle_cancels_most_of_the_internal_force():
    p_only = run(config.compose([*SHORT, "agent=p_only"]), progress=False, trace_rigs=())
    oracle = run(config.compose([*SHORT, "agent=oracle"]), progress=False, trace_rigs=())
    before = p_only.phases["exploit"]["internal_rms_force_N"][0]
    after = oracle.phases["exploit"]["internal_rms_force_N"][0]
    assert before > 10.0
    assert after < before / 20


@pytest.mark.parametrize(
    "overrides, expected",
    [
        (["rig=simulation"], [-K_SIM, K_SIM]),
        (["rig=chain", "rig.n_rams=3"], [-K_SIM, -2 * K_SIM, -K_SIM]),
    ],
)
def test_cell_sensitivity_is_the_spring_law(overrides, expected):
    """At rest (no motion) the loops settle exactly at the shifted reference: the spring law, k delta per spring."""
    cfg = config.compose([*SHORT, "task.amplitude=0", *overrides])
    rig = config.rig_description(cfg)
    sensitivity = cell_sensitivity(_context(cfg, n_rams=rig.n_rams, rig=rig))
    assert_allclose(np.abs(sensitivity), np.abs(expected), rtol=2e-3)
    assert np.sign(sensitivity[0]) == -1.0  # ram 1 extends towards the object: less tension
    if rig.n_rams == 2:
        assert np.sign(sensitivity[1]) == 1.0


def test_admittance_law_and_its_filter():
    """dx = -s K_f y with y_k = a y_{k-1} + (1 - a) F_k, a = exp(-T / tau): a constant F gives y = F (1 - a^k)."""
    cfg = config.compose([*SHORT, "admittance.gain=1e-3", "admittance.time_constant_s=0.05"])
    agent = AdmittanceAgent(_context(cfg, agent="admittance"), sensitivity=np.array([-K_SIM, K_SIM]))
    a = math.exp(-0.01 / 0.05)
    force = np.array([[10.0, 10.0]])
    obs = Observation(force=force, previous_force=force, trajectory_error=np.zeros((1, 2)), correction=np.zeros((1, 2)))
    for k in range(1, 6):
        dx = agent.act(obs, explore=False)
        y = 10.0 * (1.0 - a**k)
        assert_allclose(dx[0], [1e-3 * y, -1e-3 * y], rtol=1e-12)  # tension: ram 1 towards +x, ram 2 towards -x


def test_admittance_reduces_the_force_by_the_loop_gain():
    """Quasi-static: with both rams' gain K_f on a spring k, F = F_0 / (1 + 2 k K_f) (small K_f, slow sine)."""
    gain = 1e-4
    cfg_args = [*SHORT, "agent=admittance", f"admittance.gain={gain}", "admittance.time_constant_s=0"]
    p_only = run(config.compose([*SHORT, "agent=p_only"]), progress=False, trace_rigs=())
    adm = run(config.compose(cfg_args), progress=False, trace_rigs=())
    ratio = adm.phases["exploit"]["rms_force_N"][0] / p_only.phases["exploit"]["rms_force_N"][0]
    assert ratio == pytest.approx(1.0 / (1.0 + 2 * K_SIM * gain), rel=0.05)


class _Dial(FixedAgent):
    """A toy Recoverable agent: one number per ram, acted on directly."""

    def __init__(self, context):
        super().__init__(context)
        self.value = np.zeros((context.n_trials, context.n_rams))

    def act(self, observation, *, explore):
        return self.value.copy()

    def snapshot(self):
        return self.value.copy()

    def restore(self, saved, mask):
        self.value[mask] = saved[mask]

    def keep_snapshot(self, saved, mask):
        saved[mask] = self.value[mask]

    def reinitialize(self, mask):
        self.value[mask] = -1.0


def test_safety_rules_guard_any_recoverable_agent():
    cfg = config.compose(SHORT)
    dial = _Dial(_context(cfg))
    assert isinstance(dial, Recoverable)
    rule = SafetyRule(
        "rollback", dial, max_force=100.0, save_threshold=np.array([30.0]), window_instants=2, trigger_fraction=0.5
    )
    dial.value[:] = 7.0
    rule.after_update(np.array([[5.0, 5.0]]))
    rule.after_update(np.array([[5.0, 5.0]]))  # a good window: 7 is kept
    dial.value[:] = 9.0
    rule.intervene(rule.triggered(np.array([[60.0, 0.0]])))
    assert dial.value.tolist() == [[7.0, 9.0]]
    reinit = SafetyRule(
        "reinit", dial, max_force=100.0, save_threshold=np.array([30.0]), window_instants=2, trigger_fraction=0.5
    )
    reinit.intervene(reinit.triggered(np.array([[0.0, 101.0]])))
    assert dial.value.tolist() == [[7.0, -1.0]]
