"""The parameters a fit may free, their bounds and coordinates, and a candidate machine from their values.

An entry of ``identify.params`` is a config key, optionally with bounds:
``hydraulics.bulk_modulus`` or ``hydraulics.bulk_modulus:2e8:2e9``. Without
bounds a key ranges over [start / f, start x f] (``identify.bound_factor``
f) about its value in the rig's config. A key whose range is all positive is
fitted in log coordinates (z = ln value: a step in z is a relative change);
one whose range reaches 0 in linear coordinates scaled by the range's width.
Default bounds are narrowed to where the physics step is stable
(:meth:`ConfigCandidates.clip_to_stable`); bounds given are not (a corner past
the stable step is refused, naming ``sim.dt``).
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple, cast

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hydromj import config as config_mod
from hydromj.errors import ConfigError
from hydromj.hydraulics.parameters import CylinderParameters

FIXED_BY_MODEL = ("stroke", "viscous_friction", "control_period")
"""Cylinder fields the model is built with (a joint's range, MuJoCo's damping, the sampling): not fitted."""
FRICTION = ("coulomb_friction", "static_friction")
FILTER_KEY = "sensors.load_cell_filter_rad_s"
CLIP_ITERATIONS = 24
"""Bisections that narrow a default bound to the stable step (to 6e-8 of its ln range)."""
MAX_CLIP_CORNERS = 256
"""Corners of the default bounds checked together when narrowing them (all of them up to 8 such keys)."""


def cylinder_fields() -> list[str]:
    """The ``CylinderParameters`` fields a fit may free."""
    return [f.name for f in dataclasses.fields(CylinderParameters) if f.name not in FIXED_BY_MODEL]


def allowed_keys(cylinders: Sequence[str]) -> str:
    """The spellings of a fittable key, for error messages."""
    return (
        f"hydraulics.<field>, rig.cylinders.<{'|'.join(cylinders)}>.<field>, control.kp, {FILTER_KEY}; "
        f"fields: {', '.join(cylinder_fields())}"
    )


@dataclasses.dataclass(frozen=True)
class FreeParameter:
    """One fitted key.

    Attributes:
      key: its config key, as spelled in ``identify.params``.
      start: the value the fit starts from (the config's, inside the bounds).
      lower, upper: its bounds.
      field: the cylinder field it sets (None for the load-cell filter).
      cylinder: the one cylinder it sets (None: every cylinder it reaches by the config's rules).
      default_bounds: its bounds are the default [value / f, value x f] (not given as ``KEY:LOWER:UPPER``).
    """

    key: str
    start: float
    lower: float
    upper: float
    field: str | None
    cylinder: str | None = None
    default_bounds: bool = False

    @property
    def logarithmic(self) -> bool:
        """Fitted as ln value (the range is all positive)."""
        return self.lower > 0

    def to_z(self, value: float | np.ndarray) -> np.ndarray:
        """The fit's coordinate of ``value``."""
        v = np.asarray(value, dtype=np.float64)
        return np.log(v) if self.logarithmic else v / (self.upper - self.lower)

    def from_z(self, z: float | np.ndarray) -> np.ndarray:
        """The value at coordinate ``z`` (clipped into the bounds against rounding)."""
        zz = np.asarray(z, dtype=np.float64)
        v = np.exp(zz) if self.logarithmic else zz * (self.upper - self.lower)
        return np.clip(v, self.lower, self.upper)

    @property
    def z_bounds(self) -> tuple[float, float]:
        """The bounds in the fit's coordinate."""
        return float(self.to_z(self.lower)), float(self.to_z(self.upper))


class Candidate(NamedTuple):
    """One machine a fit tries: each cylinder's parameters and the load-cell filter's pole (None: no filter)."""

    cylinders: tuple[CylinderParameters, ...]
    load_cell_pole: float | None


def _split(entry: str) -> tuple[str, float | None, float | None]:
    key, *bounds = str(entry).split(":")
    if not bounds:
        return key, None, None
    if len(bounds) != 2:
        raise ConfigError(f"identify.params: {entry}: write KEY or KEY:LOWER:UPPER")
    try:
        lower, upper = float(bounds[0]), float(bounds[1])
    except ValueError:
        raise ConfigError(f"identify.params: {entry}: bounds must be numbers (KEY:LOWER:UPPER)") from None
    if not (math.isfinite(lower) and math.isfinite(upper) and 0 <= lower < upper):
        raise ConfigError(f"identify.params: {entry}: need finite bounds 0 <= LOWER < UPPER")
    return key, lower, upper


class ConfigCandidates:
    """The machines of a rig config with its free parameters set: values ``(P,)`` -> :class:`Candidate`.

    A value is applied as the config key it is (``hydraulics.*`` reaches every
    cylinder that no ``rig.cylinders`` entry overrides, exactly as in a later
    run that loads ``identified.yaml``), then the config's own adapter builds
    the cylinders.
    """

    def __init__(self, cfg: DictConfig, entries: Sequence[str], bound_factor: float) -> None:
        self._cylinders = config_mod.cylinder_names(cfg)
        self._base: dict[str, Any] = {
            "rig": {
                "kind": str(cfg.rig.kind),
                "n_rams": int(cfg.rig.n_rams),
                "cylinders": OmegaConf.to_container(cfg.rig.cylinders),
            },
            "hydraulics": OmegaConf.to_container(cfg.hydraulics),
            "control": {"kp": float(cfg.control.kp)},
        }
        self._filter = None if cfg.sensors.load_cell_filter_rad_s is None else float(cfg.sensors.load_cell_filter_rad_s)
        if not entries:
            raise ConfigError(f"identify.params: empty; give the keys to fit, e.g. [{FILTER_KEY}]")
        start = config_mod.ram_parameters(cfg)
        free: list[FreeParameter] = []
        for entry in entries:
            key, lower, upper = _split(entry)
            if key in [p.key for p in free]:
                raise ConfigError(f"identify.params: {key} given twice")
            free.append(self._free(key, lower, upper, start, bound_factor))
        self.free = tuple(free)
        self._check_bounds()
        self._check_effects()

    def _free(
        self, key: str, lower: float | None, upper: float | None, start: list[CylinderParameters], factor: float
    ) -> FreeParameter:
        parts = key.split(".")
        field, cylinder = None, None
        if key == FILTER_KEY:
            value = self._filter
        elif key == "control.kp":
            field, value = "proportional_gain", start[0].proportional_gain
        elif len(parts) == 2 and parts[0] == "hydraulics" and parts[1] in cylinder_fields():
            field = parts[1]
            value = getattr(CylinderParameters(**cast(dict, self._base["hydraulics"])), field)
        elif len(parts) == 4 and parts[:2] == ["rig", "cylinders"] and parts[3] in cylinder_fields():
            if parts[2] not in self._cylinders:
                raise ConfigError(
                    f"identify.params: {key}: no cylinder {parts[2]}; allowed: {', '.join(self._cylinders)}"
                )
            field, cylinder = parts[3], parts[2]
            value = getattr(start[self._cylinders.index(cylinder)], field)
        else:
            raise ConfigError(f"identify.params: {key}: cannot be fitted; allowed: {allowed_keys(self._cylinders)}")
        default = lower is None or upper is None
        if lower is None or upper is None:
            if value is None or not (math.isfinite(value) and value > 0):
                raise ConfigError(
                    f"identify.params: {key} is {value} in this config: give its bounds, {key}:LOWER:UPPER"
                )
            lower, upper = value / factor, value * factor
        if key == FILTER_KEY and lower <= 0:
            raise ConfigError(f"identify.params: {key}: the filter's pole needs LOWER > 0 [rad/s]")
        begin = min(max(value if value is not None and math.isfinite(value) else lower, lower), upper)
        return FreeParameter(key, float(begin), float(lower), float(upper), field, cylinder, default)

    def _check_bounds(self) -> None:
        """Refuse a bound at which a cylinder is not physical (``CylinderParameters.validate``), naming the key."""
        for i, p in enumerate(self.free):
            for bound in (p.lower, p.upper):
                values = self.start.copy()
                values[i] = bound
                try:
                    for name, prm in zip(self._cylinders, self(values).cylinders):
                        prm.validate(prefix=f"rig.cylinders.{name}")
                except ConfigError as exc:
                    raise ConfigError(f"identify.params: {p.key} up to {bound:g}: {exc}") from None

    def _check_effects(self) -> None:
        """Refuse a key that moves no cylinder of this rig (every cylinder overrides it)."""
        base = self(self.start)
        for i, p in enumerate(self.free):
            if p.field is None:
                continue
            moved = self.start.copy()
            moved[i] = p.upper if p.start < p.upper else p.lower
            if self(moved).cylinders == base.cylinders:
                overridden = f"rig.cylinders.<{'|'.join(self._cylinders)}>.{p.field}"
                raise ConfigError(
                    f"identify.params: {p.key} moves no cylinder of this rig ({overridden} set it); fit those keys"
                )

    def clip_to_stable(self, stable_step: Callable[[Candidate], float], dt: float) -> list[str]:
        """Narrow the default bounds to machines whose physics step ``dt`` [s] is stable; returns a note per key.

        ``stable_step(machine)`` is the machine's largest stable step [s] (its
        cylinders' ``max_stable_timestep``). Each default bound is first moved
        towards the start along its own key, then all of them together (in the
        same fraction of their ln ranges) until every corner of the default
        bounds is stable, the other keys at their starts. Bounds given as
        ``KEY:LOWER:UPPER`` are kept (the corner check refuses them). Nothing is
        narrowed if the start itself is past the limit.
        """
        start = self.start
        if stable_step(self(start)) < dt:
            return []
        wide = {i: (p.lower, p.upper) for i, p in enumerate(self.free) if p.default_bounds}
        kept = {(i, side): 1.0 for i in wide for side in (0, 1)}  # fraction of the ln range from the start kept

        def bound(i: int, side: int, fraction: float) -> float:
            return float(start[i] * (wide[i][side] / start[i]) ** fraction)

        def stable(values: np.ndarray) -> bool:
            return stable_step(self(values)) >= dt

        def widest(is_stable: Callable[[float], bool]) -> float:
            if is_stable(1.0):
                return 1.0
            low, high = 0.0, 1.0
            for _ in range(CLIP_ITERATIONS):
                middle = 0.5 * (low + high)
                low, high = (middle, high) if is_stable(middle) else (low, middle)
            return low

        for i, side in kept:

            def alone(fraction: float, i: int = i, side: int = side) -> bool:
                values = start.copy()
                values[i] = bound(i, side, fraction)
                return stable(values)

            kept[(i, side)] = widest(alone)
        corners = list(itertools.product(*[(0, 1) for _ in wide]))
        if len(corners) > MAX_CLIP_CORNERS:
            rng = np.random.default_rng(0)
            corners = [corners[j] for j in rng.choice(len(corners), MAX_CLIP_CORNERS, replace=False)]

        def together(scale: float) -> bool:
            for corner in corners:
                values = start.copy()
                for i, side in zip(wide, corner):
                    values[i] = bound(i, side, scale * kept[(i, side)])
                if not stable(values):
                    return False
            return True

        scale = widest(together)
        notes = []
        free = list(self.free)
        for i, (lower, upper) in wide.items():
            low, high = bound(i, 0, scale * kept[(i, 0)]), bound(i, 1, scale * kept[(i, 1)])
            if (low, high) == (lower, upper):
                continue
            free[i] = dataclasses.replace(free[i], lower=min(low, start[i]), upper=max(high, start[i]))
            notes.append(
                f"identify.params: {free[i].key}'s default bounds [{lower:.4g}, {upper:.4g}] narrowed to "
                f"[{low:.4g}, {high:.4g}]: past them the physics step sim.dt={dt:g} s is not stable "
                f"(KEY:LOWER:UPPER gives your own)"
            )
        self.free = tuple(free)
        return notes

    @property
    def start(self) -> np.ndarray:
        """``(P,)`` the start values."""
        return np.array([p.start for p in self.free])

    def __call__(self, values: Sequence[float] | np.ndarray) -> Candidate:
        """The machine with the free parameters at ``values`` ``(P,)``."""
        tree = copy.deepcopy(self._base)
        pole = self._filter
        for p, v in zip(self.free, values):
            v = float(v)
            if p.field is None:
                pole = v
            elif p.cylinder is not None:
                entries = tree["rig"]["cylinders"]
                entries[p.cylinder] = {**(entries.get(p.cylinder) or {}), p.field: v}
            elif p.key == "control.kp":
                tree["control"]["kp"] = v
            else:
                tree["hydraulics"][p.field] = v
        return Candidate(tuple(config_mod.ram_parameters(OmegaConf.create(tree))), pole)

    def for_the_model(self) -> Candidate:
        """The machine to build the model with: the start, but seal friction at its upper bound where freed
        (MuJoCo's friction-loss constraint is wired only for a cylinder built with friction)."""
        values = [p.upper if p.field in FRICTION else p.start for p in self.free]
        return self(values)
