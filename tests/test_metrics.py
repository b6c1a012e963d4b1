"""Every key of a phase's metrics against numpy on the samples, and c1 (Eq. 13) on real runs."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hydromj import config
from hydromj.metrics import PhaseStatistics, distribution
from hydromj.runner import Episode


def test_phase_statistics_equal_numpy_on_the_samples():
    rng = np.random.default_rng(4)
    n_rigs, n_rams, n_sub = 4, 2, 10
    stats = PhaseStatistics("exploit", 40.0, 50.0, n_rigs, n_rams)
    forces, corrections = [], []
    for _ in range(25):
        # Mostly tension, mostly compression, both, and always tension (min > 0).
        f = rng.normal(0.0, 5.0, size=(n_sub, n_rigs)) * [1, 1, 1, 0.1] + np.array([2.0, -3.0, 0.0, 30.0])
        dx = rng.normal(0.0, 1e-3, size=(n_rigs, n_rams))
        stats.add(f, dx)
        forces.append(f)
        corrections.append(np.repeat(dx[None], n_sub, axis=0))
    f = np.concatenate(forces)  # (T, B)
    dx = np.concatenate(corrections)  # (T, B, N)
    out = stats.summary(with_corrections=True)
    assert out["t_start_s"] == 40.0 and out["t_end_s"] == 50.0
    assert_allclose(out["rms_force_N"], np.sqrt(np.mean(f**2, axis=0)), rtol=1e-12)
    assert_allclose(out["peak_abs_force_N"], np.abs(f).max(axis=0), rtol=1e-12)
    assert_allclose(out["p2p_force_N"], f.max(axis=0) - f.min(axis=0), rtol=1e-12)
    assert_allclose(out["mean_force_N"], f.mean(axis=0), rtol=1e-12)
    rms_dx = np.sqrt(np.mean(dx**2, axis=0))
    assert_allclose(out["rms_correction_1_m"], rms_dx[:, 0], rtol=1e-12)
    assert_allclose(out["rms_correction_2_m"], rms_dx[:, 1], rtol=1e-12)
    assert_allclose(out["c1"], rms_dx[:, 0] / (rms_dx[:, 0] + rms_dx[:, 1]), rtol=1e-12)
    # The peak comes from the tension side in some rig (so min-only would miss it), and one rig never compresses.
    assert np.any(f.max(axis=0) > np.abs(f.min(axis=0)))
    assert f[:, 3].min() > 0


def test_baseline_has_no_correction_keys():
    stats = PhaseStatistics("baseline", 0.0, 1.0, 1, 2)
    stats.add(np.ones((10, 1)), np.zeros((1, 2)))
    assert "c1" not in stats.summary(with_corrections=False)


@pytest.mark.parametrize("dx, c1", [((1e-3, 0.0), 1.0), ((0.0, 1e-3), 0.0), ((3e-3, -1e-3), 0.75)])
def test_c1_on_a_run_where_the_rams_correct_by_known_amounts(dx, c1):
    """Eq. 13 on a run: c1 = rms(dx1) / (rms(dx1) + rms(dx2)); only ram 1 correcting gives 1."""
    cfg = config.compose(["task=sine", "task.baseline_s=0.5", "task.learn_s=0.5", "task.exploit_s=0.5"])
    episode = Episode(cfg)
    while not episode.done:
        correction = np.array([dx]) if episode.phase.corrections else np.zeros((1, 2))
        episode.advance(correction)
    phases = episode.summaries()
    for name in ("learning", "exploit"):
        assert_allclose(phases[name]["c1"], c1, atol=1e-15)
        assert_allclose(phases[name]["rms_correction_1_m"], abs(dx[0]), rtol=1e-12)
        assert_allclose(phases[name]["rms_correction_2_m"], abs(dx[1]), rtol=1e-12)


def test_distribution_of_per_trial_values():
    v = np.array([4.0, 1.0, np.nan, 3.0, 2.0])
    d = distribution(v)
    assert d == {"median": 2.5, "mean": 2.5, "q1": 1.75, "q3": 3.25, "min": 1.0, "max": 4.0}


@pytest.mark.parametrize(
    "shares, ok",
    [((0.3, 0.7), True), ((0.7, 0.3), True), ((0.29, 0.71), False), ((0.5, 0.5), True), ((1.0, 0.0), False)],
)
def test_sharing_ok_is_every_share_within_0_6_to_1_4_of_its_target(shares, ok):
    """Two rams, target [0.5, 0.5]: the band [0.6, 1.4] of the target is Eq. 13's c1 in [0.3, 0.7]."""
    stats = PhaseStatistics("exploit", 0.0, 1.0, 1, 2)
    stats.add(np.zeros((10, 1, 2)), np.array([shares]) * 1e-3)
    out = stats.summary(True, sharing_target=np.array([[0.5, 0.5]]))
    assert_allclose(out["sharing"][0], shares, rtol=1e-12)
    assert bool(out["sharing_ok"][0]) is ok


def test_ideal_sharing_of_a_three_ram_baseline():
    """Tracking errors (e, -e, e): dx* = e - mean(e) = e/3 (2, -4, 2): shares [0.25, 0.5, 0.25]."""
    stats = PhaseStatistics("baseline", 0.0, 1.0, 1, 3)
    e = np.sin(np.linspace(0, 6, 50))[:, None, None] * np.array([1.0, -1.0, 1.0])
    stats.add(np.zeros((50, 1, 3)), np.zeros((1, 3)), springs=np.zeros((50, 1, 2)), tracking_error=e)
    assert_allclose(stats.ideal_sharing()[0], [0.25, 0.5, 0.25], rtol=1e-12)


def test_n_ram_statistics_equal_numpy_on_the_samples():
    """Per-ram cells, springs, grasp and tracking errors: every running statistic equals numpy on all samples."""
    rng = np.random.default_rng(9)
    n_rigs, n_rams, n_springs, n_sub, periods = 3, 3, 2, 10, 20
    stats = PhaseStatistics("exploit", 0.0, 1.0, n_rigs, n_rams, n_springs)
    cells, springs, tracking, task = [], [], [], []
    for p in range(periods):
        c = rng.normal(0.0, 5.0, size=(n_sub, n_rigs, n_rams))
        c[0] += 40.0 * (p == 7)  # a peak at a period's first sample
        c[1, :, 1] -= 60.0 * (p == 9)  # ram 2's peak in compression
        s = rng.normal(1.0, 3.0, size=(n_sub, n_rigs, n_springs))
        s[0] -= 30.0 * (p == 3)  # a spring's minimum early, never matched later
        e = rng.normal(0.0, 1e-3, size=(n_sub, n_rigs, n_rams))
        g = rng.normal(0.0, 2e-3, size=(n_sub, n_rigs, n_rams))
        stats.add(c, np.zeros((n_rigs, n_rams)), springs=s, tracking_error=e, task_error=g)
        cells.append(c), springs.append(s), tracking.append(e), task.append(g)
    c, s, e, g = (np.concatenate(x) for x in (cells, springs, tracking, task))
    out = stats.summary(with_corrections=False)
    assert_allclose(out["cell_rms_force_N"], np.sqrt(np.mean(c**2, axis=0)), rtol=1e-12)
    assert_allclose(stats.cell_peak(), np.abs(c).max(axis=0), rtol=0)
    assert_allclose(out["internal_rms_force_N"], np.sqrt(np.mean(s**2, axis=(0, 2))), rtol=1e-12)
    assert_allclose(out["internal_peak_force_N"], np.abs(s).max(axis=(0, 2)), rtol=0)
    assert_allclose(out["internal_p2p_force_N"], (s.max(axis=0) - s.min(axis=0)).max(axis=1), rtol=0)
    assert_allclose(out["tracking_rms_m"], np.sqrt(np.mean(g**2, axis=0)), rtol=1e-12)
    ideal = np.sqrt(np.mean((e - e.mean(axis=2, keepdims=True)) ** 2, axis=0))
    assert_allclose(out["sharing_target"], ideal / ideal.sum(axis=1, keepdims=True), rtol=1e-12)
