"""``python -m hydromj.compare``: its contract (keys, columns, files) and its learning-time measure."""

from __future__ import annotations

import csv
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from hydromj import compare


@pytest.mark.parametrize(
    "arg, message",
    [
        ("trails=3", "trails: unknown key; allowed top-level keys: trials, rl_seeds"),
        ("methods=srv,pid", "methods=srv,pid: allowed: p_only, admittance, oracle, srv, srv_comm, ppo, sac, ippo"),
        ("cases=moon", "cases=moon: allowed: sine, stiffness, stopstart, chain3, two_arms"),
        ("trials=0", "trials=0: must be >= 1"),
    ],
)
def test_bad_keys_are_one_line_and_exit_2(tmp_path, arg, message):
    proc = subprocess.run(
        [sys.executable, "-m", "hydromj.compare", arg, f"outdir={tmp_path / 'out'}"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"error: {message}" or message in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_every_column_of_a_small_comparison_is_the_direct_run_of_its_case(tmp_path):
    """compare.csv against ``python -m hydromj.train`` of the same case, method and seed, column by column.

    rms / p-p medians, quartiles and the median's bootstrap interval are recomputed from the train run's
    per-trial metrics; sharing and runaways likewise; experience is the online learning (30 s) for SRV.
    """
    import json

    from hydromj.compare.report import median_interval

    out = tmp_path / "cmp"
    args = ["trials=3", "methods=p_only,oracle,srv", "cases=sine", f"outdir={out}", "jobs=2", "curve_trials=2"]
    proc = subprocess.run(
        [sys.executable, "-m", "hydromj.compare", *args], capture_output=True, text=True, cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    with open(out / "compare.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == list(compare.CSV_COLUMNS)
    assert [r["method"] for r in rows] == ["p_only", "oracle", "srv"]
    for r in rows:
        direct = tmp_path / r["method"]
        train = subprocess.run(
            [
                sys.executable,
                "-m",
                "hydromj.train",
                *compare.CASES["sine"].overrides,
                *compare.cases.METHOD_OVERRIDES[r["method"]],
                "trials=3",
                "seed=0",
                "record.mcap=false",
                f"outdir={direct}",
            ],
            capture_output=True,
            text=True,
            cwd=tmp_path,
        )
        assert train.returncode == 0, train.stderr
        metrics = json.loads((direct / "metrics.json").read_text())
        exploit = metrics["phases"]["exploit"]
        rms, p2p = np.asarray(exploit["internal_rms_force_N"]), np.asarray(exploit["internal_p2p_force_N"])
        assert (r["rig"], r["task"], r["seeds"], r["trained_on"]) == ("simulation", "sine", "3", "-")
        expected = {
            "exploit_rms_force_N_median": np.median(rms),
            "exploit_p2p_force_N_median": np.median(p2p),
            "exploit_rms_force_N_q1": np.percentile(rms, 25),
            "exploit_rms_force_N_q3": np.percentile(rms, 75),
            "exploit_rms_force_N_ci_low": median_interval(rms)[0],
            "exploit_rms_force_N_ci_high": median_interval(rms)[1],
        }
        for key, value in expected.items():
            assert float(r[key]) == pytest.approx(value, rel=1e-5), (r["method"], key)
        sharing = np.nan if r["method"] == "p_only" else np.mean(exploit["sharing_ok"])
        assert float(r["sharing"]) == pytest.approx(sharing, nan_ok=True), r["method"]
        assert int(r["runaways"]) == int(np.sum(metrics["runaway"])), r["method"]
        assert float(r["experience_s"]) == (30.0 if r["method"] == "srv" else 0.0)
        assert int(r["updates"]) == (3000 if r["method"] == "srv" else 0)
        assert r["action_limit_m"] == "nan" and float(r["wall_s"]) > 0
        learning_time = float(r["learning_time_s"])
        assert (0 < learning_time <= 30) if r["method"] == "srv" else np.isnan(learning_time)
    assert (out / "compare.md").is_file() and (out / "compare.png").stat().st_size > 1000
    assert (out / "learning_curves.png").stat().st_size > 1000
    assert "[3/3]" in proc.stderr  # progress


@pytest.mark.slow
def test_the_policies_interface_does_not_limit_the_comparators():
    """The oracle and the admittance law through the deep-RL action interface reach their own forces.

    Each runs unclipped and through :class:`ThroughPolicyUnits` (its correction as a policy action, mapped
    back by the same ``PolicyUnits.action`` a trained policy's goes through) on every case: the exploit
    rms must agree within 5 %. The former interface (actions of 2 mm clipped at +/- 1) fails this.
    """
    from hydromj.agents.observation import PolicyUnits
    from hydromj.compare.cases import ACTION_LIMIT_M, ACTION_UNIT_M

    fair = PolicyUnits(np.ones(2), ACTION_UNIT_M, ACTION_LIMIT_M)
    former = PolicyUnits(np.ones(2), 0.002)
    off_before = []
    for name, case in compare.CASES.items():
        for method in ("oracle", "admittance"):
            free = np.median(compare.evaluate(method, case, 1, learn_s=5)["rms"])
            through = np.median(compare.evaluate(method, case, 1, learn_s=5, through=fair)["rms"])
            assert through == pytest.approx(free, rel=0.05), (name, method, free, through)
            clipped = np.median(compare.evaluate(method, case, 1, learn_s=5, through=former)["rms"])
            off_before.append(abs(clipped / free - 1.0) > 0.05)
    assert sum(off_before) >= 4, "at 2 mm the interface limits the comparators on several cases"


def test_deep_rl_rows_use_distinct_trials_per_policy_seed(tmp_path):
    """Each training seed's policy is evaluated on its own trials: together they are trials 0 .. trials - 1."""
    import json

    from hydromj.compare.report import median_interval

    out = tmp_path / "cmp"
    args = [
        "trials=4",
        "rl_seeds=2",
        "ppo_steps=2048",
        "methods=p_only,ppo",
        "cases=sine",
        "curve_trials=2",
        f"outdir={out}",
    ]
    proc = subprocess.run(
        [sys.executable, "-m", "hydromj.compare", *args], capture_output=True, text=True, cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    rows = json.loads((out / "compare.json").read_text())["rows"]
    ppo = next(r for r in rows if r["method"] == "ppo")
    assert ppo["trial_indices"] == [0, 1, 2, 3] and ppo["seeds"] == "2x2"
    assert ppo["action_limit_m"] == 0.05 and ppo["experience_s"] == pytest.approx(20.48)
    assert ppo["updates"] == 320  # one rollout of 2048: 10 epochs x 32 minibatches of 64
    # Its interval resamples the two training seeds (each seed's block of trials), not the four trials.
    assert (ppo["exploit_rms_force_N_ci_low"], ppo["exploit_rms_force_N_ci_high"]) == median_interval(
        np.asarray(ppo["rms_per_trial"]), blocks=2
    )
    policies = [str(out / "policies" / f"ppo_sine_seed{100 + s}.zip") for s in range(2)]
    # The row is one batched run over both policies' blocks: it equals each policy run alone on its block.
    for s, policy in enumerate(policies):
        alone = compare.evaluate("ppo", compare.CASES["sine"], 2, trial_offset=2 * s, policy=policy)
        assert alone["trials"] == [2 * s, 2 * s + 1]
        assert alone["rms"] == pytest.approx(ppo["rms_per_trial"][2 * s : 2 * s + 2], rel=1e-9)
    swapped = compare.evaluate("ppo", compare.CASES["sine"], 2, policy=policies[1])
    assert swapped["rms"] != pytest.approx(ppo["rms_per_trial"][:2], rel=1e-6)  # the policies differ


def test_sac_takes_one_gradient_step_per_transition(tmp_path):
    """SAC as its authors set it up: after SB3's 100 learning-start transitions, one update per transition."""
    from hydromj.compare.training import train_policy

    info = train_policy("sac", compare.CASES["sine"], 100, 320, str(tmp_path / "sac.zip"))
    assert info["steps"] == 320
    # One vector step of 16 rigs: 16 transitions and 16 updates (so the count is a transition's, within one step).
    assert abs(info["updates"] - (320 - 100)) <= compare.cases.RL_ENVS


def test_the_aggregate_is_the_interquartile_mean_with_a_stratified_interval():
    from hydromj.compare.report import iqm, stratified_interval

    scores = np.array([[0.0, 10.0], [1.0, 11.0], [2.0, 12.0], [3.0, 100.0]])  # 4 runs x 2 cases
    # The middle half of the 8 scores: 2, 3, 10, 11 -> 6.5 (their mean: 17.4)
    assert iqm(scores) == pytest.approx(6.5)
    low, high = stratified_interval(scores, reps=400)
    assert low <= iqm(scores) <= high
    # Stratified: every resample keeps 4 runs of each case, so both cases stay in it; a case of constant
    # scores and another constant case give a degenerate interval.
    constant = np.array([[1.0, 5.0]] * 4)
    assert stratified_interval(constant, reps=50) == (iqm(constant), iqm(constant))


def test_a_deep_rl_aggregate_counts_training_seeds_as_its_runs():
    from hydromj.compare.report import aggregate

    def row(method, case, rms, seeds=0):
        return {
            "method": method,
            "case": case,
            "trained_on": "-" if not seeds else case,
            "policy_seeds": seeds,
            "rms_per_trial": list(rms),
            "exploit_rms_force_N_median": float(np.median(rms)),
        }

    # Two policies on each of two cases: 10 trials each, all the same per policy; scores 0.5 and 0.9 per case.
    rows = [row("p_only", c, [10.0] * 20) for c in ("sine", "chain3")]
    rows += [row("ppo", c, [5.0] * 10 + [1.0] * 10, seeds=2) for c in ("sine", "chain3")]
    ppo = next(a for a in aggregate(rows, reps=200) if a["method"] == "ppo")
    # Runs are the 2 seeds x 2 cases: scores 0.5, 0.9, 0.5, 0.9; the IQM keeps the middle two: 0.7.
    assert ppo["iqm_score"] == pytest.approx(0.7)
    assert ppo["ci_low"] == pytest.approx(0.5) and ppo["ci_high"] == pytest.approx(0.9)


def test_the_interval_of_a_deep_rl_row_resamples_training_seeds():
    """Five policies, each the same on its 20 noise-free trials: the independent runs are the 5 seeds."""
    from hydromj.compare.report import median_interval, row

    values = np.repeat([1.0, 2.0, 3.0, 4.0, 5.0], 20)
    per_trial = median_interval(values)
    per_seed = median_interval(values, blocks=5)
    assert per_seed == median_interval(np.array([1.0, 2.0, 3.0, 4.0, 5.0]))  # a block is one run
    assert per_seed[0] <= 2.0 and per_seed[1] >= 4.0  # five runs: a wide interval
    assert per_trial[0] >= 2.0 and per_trial[1] <= 4.0  # 100 "runs": far too narrow
    # A deep-RL row of five training seeds takes the per-seed interval.
    part = {
        "rms": values,
        "p2p": values,
        "sharing_ok": np.ones(100),
        "learning_time_s": [],
        "wall_s": 1.0,
        "runaways": 0,
        "trials": list(range(100)),
        "correction_peak_m": np.zeros(100),
    }
    info = {"wall_s": 1.0, "steps": 100, "updates": 1}
    r = row("ppo", "sine", [part], trained_on="sine", training=[info] * 5)
    assert (r["exploit_rms_force_N_ci_low"], r["exploit_rms_force_N_ci_high"]) == per_seed
    assert r["seeds"] == "5x20"


def test_learning_time_is_the_first_window_at_twice_the_final_rms():
    curve = compare.LearningCurve()
    phase = SimpleNamespace(name="learning")
    # Two rigs, one spring; 100 samples per period; forces that fall as 10 / (1 + t) [N] in rig 0, stay 5 N in rig 1.
    for k in range(50):
        t = 0.1 * k + np.arange(100) * 1e-3
        springs = np.stack([10.0 / (1.0 + t), np.full(100, 5.0)], axis=1)[:, :, None]
        curve.on_period(SimpleNamespace(phase=phase, t=t + 4.0, springs=springs))
    # Window j (1 s) rms of rig 0 is ~10 / (1 + j + 0.5); <= 2.5 N first in window 3 ([3, 4) s): reached at 4 s.
    got = curve.time_to(np.array([2.5, 1.0]))
    assert got[0] == 4.0
    assert np.isnan(got[1])  # never reaches 1 N


@pytest.mark.parametrize("command", [["hydromj.compare"], ["hydromj.study", "study=fig6"]])
def test_an_outdir_that_cannot_be_written_is_one_line_and_exit_2(command, tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", *command, "outdir=/proc/hydromj/out"], capture_output=True, text=True, cwd=tmp_path
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith("error: outdir=/proc/hydromj/out: cannot write there")
    assert "Traceback" not in proc.stderr


def test_a_policys_units_reload_with_their_action_limit(tmp_path):
    """Saved beside a policy and read back (as ``agent=ppo init_from=...`` does): the same clip of its actions."""
    from hydromj.agents.observation import PolicyUnits
    from hydromj.agents.policy import units_path
    from hydromj.compare.cases import ACTION_LIMIT_M, ACTION_UNIT_M

    assert ACTION_LIMIT_M != ACTION_UNIT_M  # the limit is not the default of one unit
    saved = PolicyUnits(np.array([10.0, 20.0]), ACTION_UNIT_M, ACTION_LIMIT_M)
    path = units_path(tmp_path / "policy.zip")
    saved.save(path)
    loaded = PolicyUnits.load(path)
    assert loaded.action_limit_m == ACTION_LIMIT_M and loaded.action_bound == saved.action_bound
    far = np.array([-1e3, -0.5, 0.5, 1e3])
    assert np.array_equal(loaded.action(far), saved.action(far))
    assert np.array_equal(loaded.action(far)[[0, 3]], [-ACTION_LIMIT_M, ACTION_LIMIT_M])


def test_the_stratified_bootstrap_resamples_each_case_on_its_own():
    """Two cases whose runs rank oppositely: resampling the same runs for both keeps every pair (a, 3 - a), whose
    IQM is always 1.5; resampling each case on its own does not."""
    from hydromj.compare.report import iqm, stratified_interval

    scores = np.array([[0.0, 3.0], [1.0, 2.0], [2.0, 1.0], [3.0, 0.0]])
    assert iqm(scores) == pytest.approx(1.5)
    low, high = stratified_interval(scores, reps=400)
    assert low < 1.0 and high > 2.0
