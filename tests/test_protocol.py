"""The protocol's phase rules (paper Sec. 4.2) and the timing of a learning instant.

* baseline: P control only, no corrections;
* learning: corrections chosen and weights updated at every instant;
* exploit: corrections from the learned networks, no weight updates;
* a correction is added to the ram's reference in absolute coordinates and
  held for one control period; at instant t the learner reads F(t), the last
  load-cell sample of the period just ended, and F(t - dt) of the one before.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from numpy.testing import assert_allclose, assert_array_equal

from hydromj import config
from hydromj.runner import Episode, protocol, run

SHORT = ["task=sine", "task.baseline_s=1", "task.learn_s=2"]
K_OBJ = 3000.0


def _sigmoid(x):
    return 1.0 / (1.0 + np.exp(-x))


def test_no_weight_updates_while_exploiting():
    """The same learning phase followed by 0 s or 2 s of exploiting ends with the same weights."""
    a = run(config.compose([*SHORT, "seed=5", "task.exploit_s=0"]), progress=False)
    b = run(config.compose([*SHORT, "seed=5", "task.exploit_s=2"]), progress=False)
    for k in a.weights:
        assert torch.equal(a.weights[k], b.weights[k]), k
    # While learning the weights do move.
    c = run(config.compose([*SHORT, "seed=5", "task.learn_s=2.5", "task.exploit_s=0"]), progress=False)
    assert not torch.equal(a.weights["w1"], c.weights["w1"])


def test_exploit_corrections_are_the_learned_mean_of_the_last_two_readings():
    """learn.exploit_noise=false: each exploit correction is K_n mu(F(t), F(t - dt)) of the final weights.

    Written out here with numpy from Eq. 5, using the load-cell samples in the
    trace: F(t) is the last sample of the period before, F(t - dt) the last
    sample of the period before that.
    """
    cfg = config.compose(
        [*SHORT, "seed=2", "task.exploit_s=1", "learn.exploit_noise=false", "learn.correction_gain=2e-3"]
    )
    result = run(cfg, progress=False)
    assert int(np.sum(result.extra["reinits"])) == 0, "pick a seed without safety interventions"
    tr, w = result.trace, {k: v[0].numpy() for k, v in result.weights.items()}
    n_sub = config.substeps(cfg)
    force = tr["force"][:, 0, 0]
    m = int(cfg.learn.hidden_control)
    first = int(round(3.0 / (n_sub * float(cfg.sim.dt))))  # first exploit period
    periods = range(first, first + 100)
    for p in periods:
        f_now, f_prev = force[p * n_sub - 1], force[(p - 1) * n_sub - 1]
        x = np.array([1.0, f_now, f_prev])
        for r in range(2):
            mu = w["w1"][r, :m] @ _sigmoid(w["w0"][r] @ x) + w["w1"][r, m]
            assert_allclose(tr["correction"][p * n_sub, 0, r], 2e-3 * mu, rtol=1e-10)
            # Held over the whole period.
            assert_array_equal(tr["correction"][p * n_sub : (p + 1) * n_sub, 0, r], tr["correction"][p * n_sub, 0, r])


def test_exploit_noise_on_means_sampled_corrections():
    cfg = [*SHORT, "seed=2", "task.exploit_s=1"]
    quiet = run(config.compose(cfg + ["learn.exploit_noise=false"]), progress=False)
    noisy = run(config.compose(cfg + ["learn.exploit_noise=true"]), progress=False)
    # Same learning phase, then different corrections while exploiting.
    t = quiet.trace["t"]
    learning = (t >= 1.0) & (t < 3.0)
    exploit = t >= 3.0
    assert_array_equal(quiet.trace["correction"][learning], noisy.trace["correction"][learning])
    assert not np.allclose(quiet.trace["correction"][exploit], noisy.trace["correction"][exploit])


def test_no_corrections_in_the_baseline():
    result = run(config.compose([*SHORT, "seed=1", "task.exploit_s=1"]), progress=False)
    t, dx = result.trace["t"], result.trace["correction"]
    assert np.all(dx[t < 1.0] == 0.0)
    assert np.abs(dx[t >= 1.0]).max() > 1e-5
    assert np.all(dx[(t >= 1.0) & (t < 1.0 + 1e-3)] != 0.0), "corrections start at the first learning instant"


@pytest.mark.parametrize("ram, dx, force_sign", [(0, 2e-3, -1.0), (1, 2e-3, 1.0), (0, -1e-3, 1.0)])
def test_correction_moves_the_rod_end_along_world_x(ram, dx, force_sign):
    """Corrections are absolute (world x, like the references), whichever way the ram is mounted.

    With the plan held still, a correction dx on ram 1 (left end) moves x1 by dx
    and F = k (x2 - x1 - l) changes by -k dx; on ram 2 (right end) by +k dx.
    """
    cfg = config.compose(
        ["task=sine", "task.amplitude=0.0", "task.baseline_s=0.5", "task.learn_s=2", "task.exploit_s=0"]
    )
    episode = Episode(cfg)
    correction = np.zeros((1, 2))
    while not episode.done:
        if episode.phase.corrections:
            correction[0, ram] = dx
        episode.advance(correction)
    tr = episode.trace()
    assert_allclose(tr["position"][-1, 0, ram] - tr["reference"][-1, 0, ram], dx, rtol=2e-3)
    assert_allclose(tr["force"][-1, 0], force_sign * K_OBJ * abs(dx), rtol=2e-3)  # both rams' cells


def test_runaway_is_flagged_at_the_first_sample_past_fmax():
    """A trial is a runaway once |F| >= F_max during corrections; its time is that sample's."""
    result = run(
        config.compose(
            [*SHORT, "seed=1", "task.exploit_s=1", "reward.max_force=12", "task.baseline_s=2", "learn.safety=none"]
        ),
        progress=False,
    )
    t, f = result.trace["t"], result.trace["force"][:, 0, 0]
    past = np.flatnonzero((np.abs(f) >= 12.0) & (t >= 2.0))
    assert past.size > 0
    assert bool(result.extra["runaway"][0])
    assert_allclose(result.extra["runaway_time_s"][0], t[past[0]], atol=1e-12)
    # |F| goes past 12 N in the baseline too (about 17 N rms), which does not count.
    assert np.abs(f[t < 2.0]).max() > 12.0


def test_phase_windows_follow_the_task():
    sine = protocol(config.compose(["task=sine"]))
    assert [(p.name, p.t_start_s, p.t_end_s, p.corrections, p.updates) for p in sine] == [
        ("baseline", 0.0, 10.0, False, False),
        ("learning", 10.0, 40.0, True, True),
        ("exploit", 40.0, 50.0, True, False),
    ]
    stop = protocol(config.compose(["rig=experimental", "task=stopstart"]))
    assert [(p.name, p.t_start_s, p.t_end_s) for p in stop] == [
        ("baseline", 0.0, 2.0),
        ("exploit", 2.0, 17.0),
        ("learning", 17.0, 47.0),
    ]
    assert [p.name for p in protocol(config.compose(["task=sine", "learn=false"]))] == ["baseline"]
