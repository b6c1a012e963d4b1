"""SRV learner, reward, penalties, communication: hand-checked examples."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import torch
from numpy.testing import assert_allclose

from hydromj.agents.comm import CommChannel
from hydromj.agents.reward import REWARD_SHAPES, reward
from hydromj.agents.srv import SRVSettings, SRVTeam


def _sigmoid(x):
    return 1.0 / (1.0 + np.exp(-x))


def _small_team(**overrides) -> SRVTeam:
    settings = SRVSettings(hidden_control=2, hidden_estimator=2, **overrides)
    team = SRVTeam(1, 1, settings, seed=0)
    fixed = {
        "w0": [[0.1, 0.02, -0.03], [-0.2, 0.01, 0.04]],
        "w1": [0.3, -0.4, 0.05],
        "v0": [[0.05, -0.01, 0.02], [0.1, 0.03, -0.02]],
        "v1": [0.2, -0.1, 0.3],
    }
    with torch.no_grad():
        for k, v in fixed.items():
            team.weights[k][0, 0] = torch.tensor(v, dtype=torch.float64)
    return team


def _hand_update(w, force, prev, noise, r, settings: SRVSettings):
    """Eqs. 4-8 and plain backpropagation, written out by hand in numpy."""
    y = np.array([1.0, force, prev])
    a = np.array(w["w0"]) @ y
    z = _sigmoid(a)
    w1 = np.array(w["w1"])
    mu = w1[:2] @ z + w1[2]
    b = np.array(w["v0"]) @ y
    h = _sigmoid(b)
    v1 = np.array(w["v1"])
    r_hat = _sigmoid(v1[:2] @ h + v1[2])
    sigma = settings.exploration_scale * (1.0 - r_hat)
    action = mu + sigma * noise
    s = np.sign(r - r_hat)
    err = s * (action - mu)
    new = {}
    new["w1"] = w1 + settings.output_rate * sigma * err * np.append(z, 1.0)  # Eq. 7
    # d mu / d w0_ji = w1_j z_j (1 - z_j) y_i, with the weights of the forward pass.
    new["w0"] = np.array(w["w0"]) + settings.input_rate * err * np.outer(w1[:2] * z * (1 - z), y)
    # Delta rule on (r - r_hat)^2 / 2 through the logistic output.
    delta = (r - r_hat) * r_hat * (1 - r_hat)
    new["v1"] = v1 + settings.estimator_rate * delta * np.append(h, 1.0)
    new["v0"] = np.array(w["v0"]) + settings.estimator_rate * delta * np.outer(v1[:2] * h * (1 - h), y)
    return new, action, mu, sigma, r_hat


# The paper's rates are all 0.5; distinct values make sure each reaches its own layer.
DISTINCT = dict(output_rate=0.45, input_rate=0.3, estimator_rate=0.7, exploration_scale=1.7, correction_gain=2e-3)


@pytest.mark.parametrize("settings", [{}, DISTINCT], ids=["paper", "distinct"])
@pytest.mark.parametrize("r", [0.9, 0.1])  # one above and one below r_hat
def test_update_equals_hand_computation(r, settings):
    team = _small_team(**settings)
    w = {k: v[0, 0].detach().numpy().copy() for k, v in team.weights.items()}
    noise = 0.7
    team._noise = np.full((1, 4, 1), noise)
    team._noise_pos = 0
    force, prev = -12.0, -10.5
    dx = team.act(np.array([[force]]), np.array([[prev]]))
    team.learn(np.array([[r]]))
    expect, action, mu, sigma, r_hat = _hand_update(w, force, prev, noise, r, team.settings)
    assert_allclose(dx[0, 0], team.settings.correction_gain * action, rtol=1e-12)
    assert_allclose(team.signals["sigma_mm"][0, 0], sigma, rtol=1e-12)
    for k in ("w0", "w1", "v0", "v1"):
        assert_allclose(team.weights[k][0, 0].detach().numpy(), expect[k], rtol=1e-10, atol=1e-14, err_msg=k)
        assert not np.allclose(team.weights[k][0, 0].detach().numpy(), w[k]), f"{k} did not move"


def test_sign_function_zero_means_no_control_update():
    team = _small_team()
    team._noise = np.full((1, 4, 1), 0.5)
    team._noise_pos = 0
    team.act(np.array([[3.0]]), np.array([[2.0]]))
    r_hat = float(team.signals["r_hat"][0, 0])
    before = {k: v.clone() for k, v in team.weights.items()}
    team.learn(np.array([[r_hat]]))  # S{0} = 0 and r - r_hat = 0: nothing moves
    for k in before:
        assert torch.equal(before[k], team.weights[k]), k


def test_sigma_vanishes_as_estimate_reaches_one():
    team = _small_team()
    sigmas = []
    for bias in (0.0, 2.0, 5.0, 10.0, 30.0):
        with torch.no_grad():
            team.weights["v1"][0, 0, -1] = bias
        team.act(np.array([[1.0]]), np.array([[1.0]]))
        sigmas.append(float(team.signals["sigma_mm"][0, 0]))
    assert all(a > b for a, b in zip(sigmas, sigmas[1:]))
    assert sigmas[-1] < 1e-9


@pytest.mark.parametrize("shape", sorted(REWARD_SHAPES))
def test_reward_shape_monotone_bounded_zero_at_fmax(shape):
    f = np.linspace(0.0, 150.0, 3001)
    r = reward(f, shape=shape, max_force=100.0)
    assert np.all(np.diff(r) <= 1e-15)
    assert r.min() >= 0.0 and r.max() <= 1.0
    assert_allclose(r[0], 1.0)
    assert_allclose(reward(np.array([100.0, -100.0, 120.0]), shape=shape, max_force=100.0), 0.0, atol=1e-12)
    assert_allclose(reward(-f, shape=shape, max_force=100.0), r)  # depends on |F| only


@pytest.mark.parametrize("shape", ["sqrt", "piecewise"])
def test_named_shapes_steepen_near_zero(shape):
    def slope(a, b):
        return (
            reward(np.array(a), shape=shape, max_force=100.0) - reward(np.array(b), shape=shape, max_force=100.0)
        ) / (b - a)

    assert slope(0.5, 1.5) > 3 * slope(50.0, 60.0)


def test_comm_period_and_drops():
    ch = CommChannel(2, period_instants=3, drop_prob=0.0, seed=0, gamma=0.025, cap=0.5)
    for k in range(7):
        ch.exchange(k, np.array([[k, -k], [10 + k, 20 + k]], dtype=float))
        sent_at = 3 * (k // 3)
        assert_allclose(ch.from_others()[..., 0], [[-sent_at, sent_at], [20 + sent_at, 10 + sent_at]])
    lossy = CommChannel(200, period_instants=1, drop_prob=0.3, seed=1, gamma=0.025, cap=0.5)
    for k in range(50):
        lossy.exchange(k, np.zeros((200, 2)))
    assert_allclose(lossy.delivered / lossy.sent, 0.7, atol=0.02)


def test_no_penalty_before_first_message():
    ch = CommChannel(1, period_instants=5, drop_prob=0.0, seed=0, gamma=0.025, cap=0.5)
    assert_allclose(ch.penalties(np.array([[4.0, -2.0]]), np.array([[1.0, 1.0]])), 0.0)
    ch.exchange(0, np.array([[4.0, -2.0]]))
    p = ch.penalties(np.array([[4.0, -2.0]]), np.array([[1.0, 1.0]]))
    assert_allclose(p, [[0.025 * abs(-(-2.0 - 4.0) - 2.0), 0.025 * abs((-2.0 - 4.0) - 2.0)]])


def test_trial_streams_are_seeded_by_the_global_trial_index():
    """Trial i starts from U[-a, a] weights drawn from SeedSequence((seed, i)), whatever its batch."""
    settings = SRVSettings(hidden_control=4, hidden_estimator=3, init_range=0.3)
    whole = SRVTeam(5, 2, settings, seed=11)
    part = SRVTeam(2, 2, settings, seed=11, trial_offset=3)
    for k in whole.weights:
        assert torch.equal(part.weights[k], whole.weights[k][3:5]), k
    # The documented draw order: each weight array in turn (w0, w1, v0, v1), all rams at once.
    rng = np.random.default_rng(np.random.SeedSequence((11, 3)))
    for k, shape in (("w0", (4, 3)), ("w1", (5,)), ("v0", (3, 3)), ("v1", (4,))):
        assert_allclose(part.weights[k][0].numpy(), rng.uniform(-0.3, 0.3, size=(2,) + shape), rtol=0, atol=0)
    w = torch.cat([v.reshape(-1) for v in whole.weights.values()])
    assert w.abs().max() <= 0.3 and w.min() < -0.2 and w.max() > 0.2
    assert not torch.equal(whole.weights["w0"][0], whole.weights["w0"][1])


@pytest.mark.parametrize(
    "shape, force, expected",
    [
        ("sqrt", 25.0, 0.5),
        ("sqrt", 1.0, 0.9),
        ("sqrt", 64.0, 0.2),
        ("piecewise", 2.0, 0.8),
        ("piecewise", 10.0, 0.5),
        ("piecewise", 6.0, 0.65),
        ("piecewise", 55.0, 0.25),
        ("linear", 30.0, 0.7),
    ],
)
def test_reward_values_of_the_documented_formulas(shape, force, expected):
    """sqrt: 1 - sqrt(|F| / F_max); piecewise: linear through (0, 1), (2, 0.8), (10, 0.5), (100 N, 0)."""
    assert_allclose(reward(np.array([force, -force]), shape=shape, max_force=100.0), expected, rtol=1e-12)
    # The knots scale with F_max.
    assert_allclose(reward(np.array([2.0 * force]), shape=shape, max_force=200.0), expected, rtol=1e-12)


def test_input_scale_is_the_same_as_scaling_the_input_weights():
    """Inputs s F: a team with input_scale s acts as a team reading F whose force weights are s w."""
    import dataclasses

    scaled_settings = dataclasses.replace(SRVSettings(), input_scale=0.1)
    plain, scaled = SRVTeam(1, 1, SRVSettings(), seed=3), SRVTeam(1, 1, scaled_settings, seed=3)
    for key in ("w0", "v0"):
        plain.weights[key][..., 1:] *= 0.1
    force, previous = np.array([[12.0]]), np.array([[-7.0]])
    assert_allclose(scaled.act(force, previous, explore=False), plain.act(force, previous, explore=False), rtol=1e-12)
    unscaled = SRVTeam(1, 1, SRVSettings(), seed=3).act(force, previous, explore=False)
    assert np.abs(unscaled - plain.act(force, previous, explore=False)).max() > 1e-6


def test_masked_rams_keep_every_weight():
    """learn(mask=...): a ram where the mask is false changes none of its four weight arrays; the others all do."""
    team = SRVTeam(2, 2, SRVSettings(), seed=4)
    team.act(np.array([[30.0, -30.0], [12.0, 5.0]]), np.array([[20.0, -25.0], [10.0, 4.0]]))
    before = team.snapshot()
    mask = np.array([[True, False], [False, True]])
    team.learn(np.array([[0.2, 0.9], [0.7, 0.1]]), mask=mask)
    for k in team.weights:
        after = team.weights[k].detach()
        for b, r in np.ndindex(mask.shape):
            changed = not torch.equal(after[b, r], before[k][b, r])
            assert changed == mask[b, r], (k, b, r)


def test_learning_does_not_import_sympy():
    """torch imports sympy (0.3-0.4 s, in every study worker) for some autograd paths (``grad_outputs``'
    shape checks); the learners' backward pass avoids them."""
    code = (
        "import sys, numpy as np; from hydromj.agents.srv import SRVTeam; from hydromj.agents.settings import "
        "SRVSettings; team = SRVTeam(3, 2, SRVSettings(), seed=0); team.act(np.ones((3, 2)), np.zeros((3, 2))); "
        "team.learn(np.full((3, 2), 0.4)); print('sympy' in sys.modules)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "False"
