"""Config keys reach the physics: each is read *and used* (a key read but ignored is a bug)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hydromj import config
from hydromj.hydraulics.parameters import CylinderParameters
from hydromj.runner import run


def _baseline_rms(*overrides: str) -> float:
    """rms F [N] of the P-only sine over 2-5 s (after the start-up transient)."""
    cfg = config.compose(["task=sine", "learn=false", "task.baseline_s=5", *overrides])
    trace = run(cfg, progress=False).trace
    settled = trace["t"] >= 2.0
    return float(np.sqrt(np.mean(trace["force"][settled, 0, 0] ** 2)))


def test_proportional_gain_scales_the_baseline_force_inversely():
    """Quasi-statically each ram lags by e = x_v(|v|) / (kv Kp) (the valve opening its speed needs),
    so F = k (e1 - e2) is inversely proportional to Kp. The spool and oil
    dynamics that the quasi-static picture leaves out add about 2 %."""
    rms_250 = _baseline_rms()
    rms_500 = _baseline_rms("control.kp=500")
    assert_allclose(rms_500 / rms_250, 0.5, rtol=0.03)


def test_every_hydraulics_key_reaches_each_ram():
    fields = [f.name for f in dataclasses.fields(CylinderParameters) if f.name != "proportional_gain"]
    default = CylinderParameters()
    for name in fields:
        value = getattr(default, name) * 1.1 + (1e5 if name == "return_pressure" else 0.0)
        cfg = config.compose(["task=sine", f"hydraulics.{name}={value!r}", "task.amplitude=0.1"])
        for prm in config.ram_parameters(cfg):
            assert getattr(prm, name) == pytest.approx(value, rel=1e-12), name
    cfg = config.compose(["task=sine", "control.kp=321"])
    assert all(p.proportional_gain == 321.0 for p in config.ram_parameters(cfg))


def test_per_ram_overrides_apply_to_their_ram_only():
    prm = config.ram_parameters(config.compose(["rig=experimental", "task=sine_rig"]))
    assert [p.stroke for p in prm] == [0.61, 0.20]
    assert [p.spool_gain for p in prm] == [4.06e-5, 2.64e-5]
    assert_allclose([p.spool_natural_frequency / (2 * np.pi) for p in prm], [150.0, 80.0], rtol=1e-5)
    assert all(p.supply_pressure == 7.6e6 for p in prm)


def test_object_stiffness_scales_the_baseline_force():
    """The P loops lag by the same amount whatever the object, so F is proportional to k."""
    assert_allclose(_baseline_rms("object.stiffness=6000") / _baseline_rms(), 2.0, rtol=0.02)


def test_every_key_of_every_app_has_a_meaning():
    """``--help`` prints each key's docstring: none may be missing (a new key must say what it is)."""
    from hydromj import compare
    from hydromj.config.describe import describe

    config.register("compare_app", compare.CompareConfig)
    for app in ("train", "study_app", "deploy_app", "compare_app"):
        keys = describe(app)
        assert {k for k, _, _ in keys} == {leaf.key for leaf in config.schema_leaves(app)}, app
        assert not [k for k, _, meaning in keys if not meaning.strip()], app
