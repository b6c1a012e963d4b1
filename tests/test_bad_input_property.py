"""Every key of every app, every class of value: a run either finishes finite or fails in one line.

The keys are not a hand list: they are every leaf of each app's schema
(:func:`hydromj.config.schema_leaves` for ``train``, ``study_app`` and
``deploy_app``, and ``compare_app``, which :mod:`hydromj.compare` brings). Each key
gets values of every class its type admits: valid (the default and the other
allowed values), borderline (0, tiny, huge), negative, non-finite (nan, inf),
the wrong type, and null where it is optional. A key that only matters with
a switch on (a fault's fields) is drawn with its switch on.

Allowed outcomes of composing the override (and the app's own checks):

* a ``ConfigError`` whose message is one line and names the drawn key
  (the CLIs print it and exit 2, see ``tests/test_cli.py``); or
* acceptance, and then, for the keys of a run (the train schema, shared by
  every app), a short run of the protocol whose metrics are all finite. A run
  the drawn value makes longer than :data:`MAX_SIMULATED_S` is not simulated
  (its length is what was asked for); keys of a study, a deployment and the
  comparison are checked through their apps' own validation, and their real
  runs are in their own test files.

A second, property-based test (hypothesis, derandomised so the draws are
fixed) combines two or three such overrides at a time.
"""

from __future__ import annotations

import math
import typing
from typing import Any

import numpy as np
import pytest

from hydromj import config

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st

SHORT = ["task.baseline_s=0.05", "task.learn_s=0.05", "task.exploit_s=0.02", "record.mcap=false"]
MAX_SIMULATED_S = 2.0
"""Accepted runs whose protocol is at most this long [s] are simulated."""

FLOATS = ["0", "1e-12", "1e12", "-1", "nan", "inf", "abc"]
INTS = ["0", "1", "-1", "1000000000", "1.5", "abc"]
BOOLS = ["true", "false", "maybe"]
STRS = ["bogus", "''"]
LISTS = ["[]", "[nan]", "[0.1,0.2,0.3,0.4,0.5]", "[-1]", "abc"]
INT_LISTS = ["[]", "[0]", "[-1]", "[1000000000]", "[1.5]", "abc"]
ANY_LISTS = ["[]", "[abc]", "abc"]
CYLINDER_FIELDS = ("spool_gain", "bulk_modulus", "stroke", "supply_pressure", "coulomb_friction")
"""``rig.cylinders.<actuator>.<field>``: a few fields of each kind (positive, bounded, optional physics)."""


def _values(kind: Any) -> list[str]:
    """Values of every class for a declared type."""
    optional = typing.get_origin(kind) is typing.Union and type(None) in typing.get_args(kind)
    if optional:
        kind = next(a for a in typing.get_args(kind) if a is not type(None))
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if kind is bool:
        values = BOOLS
    elif kind is int:
        values = INTS
    elif kind is float:
        values = FLOATS
    elif kind is str:
        values = STRS
    elif origin is list and args and args[0] is float:
        values = LISTS
    elif origin is list and args and args[0] is int:
        values = INT_LISTS
    elif origin is list:
        values = ANY_LISTS
    elif origin is dict:
        values = ["{}", "abc"]
    else:
        raise AssertionError(f"no value classes for type {kind!r}")
    return values + (["null"] if optional else [])


def _companions(key: str) -> list[str]:
    """Overrides that make ``key`` matter: a fault's switch, its start inside the short run, and the messages
    that a message fault disturbs."""
    parts = key.split(".")
    if parts[0] != "faults":
        return []
    out = ["comm=true"] if parts[1].startswith("comm_") else []
    if parts[-1] != "enabled":
        out.append(f"faults.{parts[1]}.enabled=true")
    if parts[-1] not in ("enabled", "start_s"):
        out.append(f"faults.{parts[1]}.start_s=0.06")
    return out


def cases(app: str) -> list[tuple[str, tuple[str, ...]]]:
    """``(drawn key, overrides)`` for every leaf key of ``app`` and every value class of its type."""
    out = []
    for leaf in config.schema_leaves(app):
        if leaf.key == "rig.cylinders":
            for field in CYLINDER_FIELDS:
                for value in FLOATS:
                    key = f"rig.cylinders.ram2_cylinder.{field}"
                    out.append((key, (f"{key}={value}",)))
            out += [
                ("rig.cylinders.nope_cylinder.spool_gain", ("rig.cylinders.nope_cylinder.spool_gain=1e-5",)),
                ("rig.cylinders.ram1_cylinder.nope", ("rig.cylinders.ram1_cylinder.nope=1",)),
            ]
            continue
        for value in _values(leaf.type):
            out.append((leaf.key, (*_companions(leaf.key), f"{leaf.key}={value}")))
    return out


def _finite(value) -> bool:
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, np.ndarray) and value.dtype.kind == "f":
        # NaN is how the metrics say "not defined" (c1 without corrections); infinities never.
        return not np.isinf(value).any()
    if isinstance(value, float):
        return not math.isinf(value)
    return True


def _names(message: str, key: str) -> bool:
    """Whether a one-line error names ``key``.

    A switch ``learn.enabled`` may be named ``learn``; an entry of the open mapping ``rig.cylinders`` whose
    actuator does not exist, by that entry (``rig.cylinders.nope_cylinder``).
    """
    short = key[: -len(".enabled")] if key.endswith(".enabled") else key
    entry = key.rsplit(".", 1)[0] if key.startswith("rig.cylinders.") else key
    return key in message or short in message or f"{entry}: no such cylinder" in message


def _app_checks(app: str, cfg) -> None:
    if app == "study_app":
        from hydromj.montecarlo import validate_study

        validate_study(cfg)
    elif app == "deploy_app":
        from hydromj.deploy.physics import check

        check(cfg)


def outcome(app: str, keys: list[str], overrides: list[str]) -> str:
    """``rejected``, ``ran`` or ``accepted`` (not simulated); AssertionError for anything a user must not see."""
    try:
        cfg = config.compose([*SHORT, *overrides], app)
        _app_checks(app, cfg)
    except config.ConfigError as exc:
        message = str(exc)
        assert "\n" not in message and message.strip(), (overrides, message)
        assert any(_names(message, k) for k in keys), (overrides, message)
        return "rejected"
    train_keys = {leaf.key for leaf in config.schema_leaves("train")}
    if app != "train" and not any(k in train_keys or k.startswith("rig.cylinders.") for k in keys):
        return "accepted"
    duration = cfg.task.baseline_s + (cfg.task.learn_s + cfg.task.exploit_s if cfg.learn.enabled else 0.0)
    if duration > MAX_SIMULATED_S:
        return "accepted"
    from hydromj.runner import run

    result = run(cfg, progress=False, trace_rigs=())
    for phase in result.phases.values():
        assert _finite(phase), (overrides, phase)
    for key, value in result.extra.items():
        assert _finite(np.asarray(value, dtype=np.float64)), (overrides, key, value)
    return "ran"


APPS = ("train", "study_app", "deploy_app")


def _judge(case: tuple[str, str, tuple[str, ...]]) -> tuple[str, str]:
    """(outcome, "") or ("failed", what went wrong) for one case (runs in a worker process)."""
    app, key, overrides = case
    try:
        return outcome(app, [key], list(overrides)), ""
    except Exception as exc:  # collect them all: one report of every hole
        text = str(exc).splitlines()[0][:300] if str(exc) else ""
        return "failed", f"{' '.join(overrides)}: {type(exc).__name__}: {text}"


@pytest.mark.slow
@pytest.mark.parametrize("app", APPS)
def test_every_key_with_every_class_of_value(app):
    """Each case on its own; the keys a train run has are covered under ``train``, the others under their app."""
    import multiprocessing

    train_keys = {leaf.key for leaf in config.schema_leaves("train")}
    drawn = [
        (app, k, o) for k, o in cases(app) if app == "train" or not (k in train_keys or k.startswith("rig.cylinders."))
    ]
    assert len(drawn) > (1000 if app == "train" else 25)
    with multiprocessing.get_context("fork").Pool(2) as pool:  # two cores: half the time
        results = pool.map(_judge, drawn, chunksize=8)
    failures = [why for verdict, why in results if verdict == "failed"]
    assert not failures, f"{len(failures)} of {len(drawn)} cases:\n" + "\n".join(failures)
    counts = {verdict: sum(v == verdict for v, _ in results) for verdict in ("rejected", "ran", "accepted")}
    assert counts["rejected"] > 0.3 * len(drawn) and counts["ran" if app == "train" else "accepted"] > 0, counts


def test_the_cases_cover_every_leaf_of_every_schema():
    """The enumeration is the schema's, so a new key cannot be left out."""
    for app in APPS:
        keys = {
            k.split(".ram2_cylinder.")[0].split(".nope_cylinder.")[0].split(".ram1_cylinder.")[0] for k, _ in cases(app)
        }
        assert keys == {leaf.key for leaf in config.schema_leaves(app)}, app


def test_every_compare_key_with_every_class_of_value():
    """``python -m hydromj.compare``'s own schema: one line naming the key, or valid options."""
    from hydromj import compare

    config.register("compare_app", compare.CompareConfig)
    drawn = cases("compare_app")
    assert {k for k, _ in drawn} == {leaf.key for leaf in config.schema_leaves("compare_app")}
    for key, overrides in drawn:
        try:
            cfg = config.compose(compare.quote_lists(list(overrides)), "compare_app")
            compare.check(cfg)
        except config.ConfigError as exc:
            assert "\n" not in str(exc) and _names(str(exc), key), (overrides, str(exc))
            continue
        opts = compare.options(cfg)
        for name in ("trials", "rl_seeds", "ppo_steps", "sac_steps", "jobs"):
            assert isinstance(opts[name], int) and opts[name] >= 1, (overrides, opts)
        assert opts["methods"] and set(opts["methods"]) <= set(compare.METHODS), (overrides, opts)


def _pairs() -> list[tuple[str, tuple[str, ...]]]:
    train_keys = {leaf.key for leaf in config.schema_leaves("train")}
    return [(k, o) for k, o in cases("train") if k in train_keys or k.startswith("rig.cylinders.")]


@settings(max_examples=80, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.sampled_from(_pairs()), min_size=2, max_size=3, unique_by=lambda p: p[0]))
def test_random_combinations_run_finite_or_fail_in_one_line(drawn):
    keys = [k for k, _ in drawn]
    overrides = [o for _, group in drawn for o in group]
    outcome("train", keys, overrides)
