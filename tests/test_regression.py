"""The paper rig's results are the regression guard.

``fixtures/paper_rig_100_trials.json`` holds the per-trial metrics of
``python -m hydromj.train task=sine comm=false|true trials=100`` (seeds
(0, 0..99)) as computed by the second-order coupling (the README's numbers; it
was re-derived once, when the coupling became second order:
``python tests/test_regression.py --write``). Every later change must reproduce them: the P-only
baseline (16.855 N rms, 24.486 N peak) and each trial's learning metrics.
The learning dynamics are chaotic (the sign of r - r_hat decides each
update), so reproducing them means computing the same floating-point numbers.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from hydromj import config
from hydromj.runner import run

FIXTURE = json.loads((Path(__file__).parent / "fixtures" / "paper_rig_100_trials.json").read_text())
CASES = sorted(FIXTURE["cases"])


def _check(case: str, n_trials: int, rtol: float, atol: float = 1e-15) -> None:
    expected = FIXTURE["cases"][case]
    overrides = [o for o in expected["overrides"] if not o.startswith("trials=")]
    result = run(config.compose([*overrides, f"trials={n_trials}", "record.mcap=false"]), progress=False)
    for phase, values in expected["phases"].items():
        for key, value in values.items():
            got = result.phases[phase][key]
            if isinstance(value, list):
                assert_allclose(
                    np.asarray(got),
                    np.asarray(value[:n_trials], dtype=float),
                    rtol=rtol,
                    atol=atol,
                    err_msg=f"{case} {phase}.{key}",
                )
            else:
                assert got == value, f"{case} {phase}.{key}"
    assert_array_equal(result.extra["runaway"], expected["runaway"][:n_trials])
    assert_array_equal(result.extra["reinits"], expected["reinits"][:n_trials])


def test_fixture_holds_the_readme_numbers():
    """The fixture is what the README reports (so the guard guards the published results)."""
    for case, median in (("comm=false", 0.747), ("comm=true", 0.593)):
        phases = FIXTURE["cases"][case]["phases"]
        assert_allclose(np.median(phases["exploit"]["rms_force_N"]), median, atol=5e-4)
        assert_allclose(phases["baseline"]["rms_force_N"][0], 16.855, atol=5e-4)
        assert_allclose(phases["baseline"]["peak_abs_force_N"][0], 24.486, atol=5e-4)
    c1 = np.asarray(FIXTURE["cases"]["comm=true"]["phases"]["exploit"]["c1"])
    assert_allclose([c1.min(), c1.max()], [0.405, 0.666], atol=5e-4)


@pytest.mark.parametrize("case", CASES)
def test_first_trials_reproduce_the_fixture(case):
    """Trials 0..9 in a batch of 10.

    A trial's result does not depend on its batch, except in the last bits:
    torch's vectorised kernels round differently for tensors of other sizes
    (one SRV step of a batch of 10 differs from the same trials in a batch of
    100 by ~1e-17), so after 50 s a batch of 10 reproduces the fixture's
    batch of 100 to about 1e-11 (measured), not bit for bit.
    """
    _check(case, 10, rtol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_all_100_trials_reproduce_the_fixture(case):
    """The fixture's own batch of 100: the same numbers to the last bits.

    On the machine that wrote the fixture it is bit for bit; on another CPU
    (here an AMD EPYC) one of the 200 trials differed in its last bits (1.2e-14
    relative in a peak force; 1.6e-13 N in a mean force of -0.0097 N): the
    vector units round one reduction differently. So the bound is 1e-12
    relative or 1e-10 N: far below any change of the algorithm, which shows up
    at 1e-3.
    """
    _check(case, 100, rtol=1e-12, atol=1e-10)


def write_fixture(path: Path) -> None:
    """Recompute the fixture with the code as it is (``python tests/test_regression.py --write``).

    Only for a change that is meant to move the paper's numbers (a physics fix), once, with the
    README's numbers updated in the same commit.
    """
    cases = {}
    for comm in ("false", "true"):
        overrides = ["task=sine", f"comm={comm}", "trials=100"]
        result = run(config.compose([*overrides, "record.mcap=false"]), progress=False)
        phases = {}
        for phase, expected in FIXTURE["cases"][f"comm={comm}"]["phases"].items():
            got = result.phases[phase]
            phases[phase] = {
                key: (np.asarray(got[key], dtype=float).tolist() if isinstance(value, list) else got[key])
                for key, value in expected.items()
            }
        cases[f"comm={comm}"] = {
            "overrides": overrides,
            "phases": phases,
            "runaway": np.asarray(result.extra["runaway"]).tolist(),
            "reinits": np.asarray(result.extra["reinits"]).tolist(),
        }
    about = (
        "Per-trial metrics of the paper rig, seeds (0, 0..99), as computed by the second-order coupling "
        "(the fluid catching up over each step with its midpoint stroke; `python tests/test_regression.py "
        "--write`): `python -m hydromj.train task=sine comm=false|true trials=100`. A regression fixture: "
        "later code must reproduce these numbers."
    )
    path.write_text(json.dumps({"_about": about, "cases": cases}, indent=1) + "\n")


if __name__ == "__main__":
    import sys

    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_regression.py --write")
    write_fixture(Path(__file__).parent / "fixtures" / "paper_rig_100_trials.json")
