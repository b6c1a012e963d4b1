"""Checks: values that are typed right but not allowed, each refused in one line naming its key.

One idiom everywhere: a check raises :class:`hydromj.errors.ConfigError`. The
objects of the lower layers check themselves the same way
(``CylinderParameters.validate``, ``SupplyParameters.validate``, ``faults.check``,
``simulator.check_batch``); :func:`validate` runs them all on a composed
config, builds the rig once, and returns it.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import cast

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hydromj import faults
from hydromj.agents.spec import get_spec, specs
from hydromj.config.adapters import (
    admittance_settings,
    cylinder_names,
    learning_period,
    machine,
    n_agents,
    parameter_key,
    profile_arguments,
    ram_parameters,
    rig_description,
    rig_xml,
    set_by,
    shared_parameters,
    srv_settings,
    supply_parameters,
)
from hydromj.config.schema import MAX_RAMS, MAX_SUBSTEPS
from hydromj.errors import ConfigError
from hydromj.machines import get_kind
from hydromj.machines import kinds as machine_kinds
from hydromj.protocol import PHASES


def _positive(cfg: DictConfig, key: str) -> None:
    value = OmegaConf.select(cfg, key)
    if value is None or not math.isfinite(value) or value <= 0:
        raise ConfigError(f"{key}={value}: must be a number > 0")


def validate(cfg: DictConfig):
    """Check values that are typed right but not allowed (raise ConfigError); returns the rig it built."""
    from hydromj.reference import PROFILES  # start-up: the profiles only when a plan is checked

    for key in ("object.stiffness", "object.free_length", "control.kp", "sim.dt", "learn.rate_hz", "task.baseline_s"):
        _positive(cfg, key)
    if cfg.object.tension_stiffness is not None:
        _positive(cfg, "object.tension_stiffness")
    if cfg.sensors.load_cell_filter_rad_s is not None:
        _positive(cfg, "sensors.load_cell_filter_rad_s")
    for key in ("encoder_resolution", "load_cell_noise", "load_cell_resolution"):
        value = cfg.sensors[key]
        if not (math.isfinite(value) and value >= 0):
            raise ConfigError(f"sensors.{key}={value}: must be a finite number >= 0 (0: off)")
    kind = machine(cfg)
    for each in machine_kinds():  # every kind's keys are in the config: each checks its own
        each.check_keys(cfg)
    if not 2 <= int(cfg.rig.n_rams) <= MAX_RAMS:
        raise ConfigError(f"rig.n_rams={cfg.rig.n_rams}: must be an integer in [2, {MAX_RAMS}]")
    kind.check(cfg)
    n = n_agents(cfg)
    for key in ("start_skew_s", "encoder_bias", "encoder_drift", "encoder_slip"):
        values = list(cfg.imperfections[key])
        if values and (len(values) != n or not all(math.isfinite(v) for v in values)):
            raise ConfigError(f"imperfections.{key}={values}: give {n} finite numbers, one per ram (or none)")
    if any(v < 0 for v in cfg.imperfections.start_skew_s):
        raise ConfigError(f"imperfections.start_skew_s={list(cfg.imperfections.start_skew_s)}: must be >= 0")
    if cfg.task.offsets is not None and len(cfg.task.offsets) != n:
        raise ConfigError(f"task.offsets={list(cfg.task.offsets)}: the rig has {n} rams; give {n} offsets (or null)")
    rig_xml(cfg)
    for key in ("task.learn_s", "task.exploit_s"):
        value = OmegaConf.select(cfg, key)
        if not math.isfinite(value) or value < 0:
            raise ConfigError(f"{key}={value}: must be a number >= 0")
    if cfg.trials < 1:
        raise ConfigError(f"trials={cfg.trials}: must be an integer >= 1")
    if cfg.seed < 0:
        raise ConfigError(f"seed={cfg.seed}: must be an integer >= 0")
    if cfg.task.profile not in PROFILES:
        raise ConfigError(f"task.profile={cfg.task.profile}: allowed: {', '.join(sorted(PROFILES))}")
    period = _validate_timing(cfg)
    try:
        shared_parameters(cfg).validate()
        cylinders = ram_parameters(cfg)
        for name, prm in zip(cylinder_names(cfg), cylinders):
            prm.validate(prefix=f"rig.cylinders.{name}")
        supply = supply_parameters(cfg)
        if not supply.ideal and len({p.supply_pressure for p in cylinders}) > 1:
            raise ConfigError(
                f"supply.pump_flow={supply.pump_flow}: one power unit needs one supply pressure for "
                f"every cylinder (remove the per-cylinder supply_pressure overrides)"
            )
        supply.validate(max(p.supply_pressure for p in cylinders))
    except ConfigError:
        raise
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    kind.check_cylinders(cfg, cylinders, lambda actuator, field_name: parameter_key(cfg, actuator, field_name))
    rig = rig_description(cfg)
    from hydromj.simulator import check_batch  # start-up: MuJoCo and the compiled loop only once the config is valid

    try:  # a study batches its blocks, a run all its trials
        if "study" in cfg:
            check_batch(rig, int(cfg.study.block_trials), key="study.block_trials")
        else:
            check_batch(rig, int(cfg.trials))
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    at_rest = rig.at_rest()
    _check_stable_timestep(cfg, rig, at_rest, period)
    from hydromj.rig import spring_timestep_limit  # start-up: MuJoCo only once the config is valid

    spring_limit, which = spring_timestep_limit(rig, at_rest)
    if cfg.sim.dt > 0.5 * spring_limit:  # half the bare limit: the servo loops add their own dynamics
        key = (
            "object.tension_stiffness"
            if "tension_bank" in which and cfg.object.tension_stiffness is not None
            else "object.stiffness"
        )
        raise ConfigError(
            f"{key}={OmegaConf.select(cfg, key)}: the object's springs need sim.dt <= "
            f"{0.5 * spring_limit:.3g} s ({which}); soften the object or shorten sim.dt"
        )
    for cylinder in rig.cylinders:
        t_c = cylinder.parameters.control_period
        if t_c > 0 and (round(t_c / cfg.sim.dt) < 1 or abs(round(t_c / cfg.sim.dt) * cfg.sim.dt - t_c) > 1e-9 * t_c):
            raise ConfigError(
                f"hydraulics.control_period={t_c}: must be a whole number of physics steps "
                f"sim.dt={cfg.sim.dt} (0: every step)"
            )
    check_reference_in_stroke(cfg, rig)
    _check_trace_memory(cfg, rig)
    _validate_learning(cfg, period)
    return rig


def _validate_timing(cfg: DictConfig) -> float:
    """The learning period, the physics step and the phases fit together; returns the period [s]."""
    period = learning_period(cfg)
    ratio = period / cfg.sim.dt
    if not (round(ratio) >= 1 and abs(ratio - round(ratio)) <= 1e-6 * ratio):
        raise ConfigError(
            f"sim.dt={cfg.sim.dt}: must divide the learning period 1/learn.rate_hz = {period:g} s "
            f"(e.g. {period / max(1, math.ceil(period / 1e-3 - 1e-9)):g})"
        )
    for key, least in (("baseline_s", 1), ("learn_s", 0), ("exploit_s", 0)):
        value = cfg.task[key] / period
        if (
            round(value) < least
            or abs(value - round(value)) > 1e-6 * max(1.0, value)
            or (round(value) == 0 and cfg.task[key] != 0)
        ):
            whole = "a whole number (>= 1)" if least else "a whole number"
            raise ConfigError(
                f"task.{key}={cfg.task[key]}: must be {whole} of learning periods 1/learn.rate_hz = {period:g} s"
            )
    if round(ratio) > MAX_SUBSTEPS:
        raise ConfigError(
            f"sim.dt={cfg.sim.dt}: at most {MAX_SUBSTEPS} physics steps per learning period "
            f"1/learn.rate_hz = {period:g} s, so sim.dt >= {period / MAX_SUBSTEPS:g} s"
        )
    order = list(cfg.task.phase_order)
    if not (order[:1] == ["baseline"] and sorted(order) == sorted(PHASES)):
        raise ConfigError(
            f"task.phase_order={order}: allowed: baseline first, then learning and exploit in either "
            f"order (e.g. [baseline, learning, exploit])"
        )
    return period


def _check_stable_timestep(cfg: DictConfig, rig, at_rest, period: float) -> None:
    """sim.dt within every cylinder's stable limit; the error names the cylinder, its mode and the keys that set it."""
    from hydromj.hydraulics.cylinder import (
        HydraulicCylinders,  # start-up: the compiled loop only once the config is valid
    )
    from hydromj.hydraulics.parameters import (  # start-up: with the cylinder component, once the config is valid
        MAX_HYDRAULIC_SUBSTEPS,
        MODE_FIELDS,
        STABILITY_LIMIT,
    )

    for cylinder in rig.cylinders:
        substeps = cylinder.parameters.hydraulic_substeps(float(cfg.sim.dt))
        if substeps > MAX_HYDRAULIC_SUBSTEPS:
            key = parameter_key(cfg, cylinder.actuator, "laminar_pressure")
            raise ConfigError(
                f"{key}={cylinder.parameters.laminar_pressure:g}: needs {substeps} chamber sub-steps per "
                f"physics step of sim.dt={cfg.sim.dt} s, more than {MAX_HYDRAULIC_SUBSTEPS}; widen the "
                f"laminar region (0: off)"
            )
    model, data = at_rest
    masses = HydraulicCylinders(model, rig.cylinders, check_timestep=False).effective_mass(data)[0]
    worst = None
    for cylinder, mass in zip(rig.cylinders, masses):
        for mode, rate in cylinder.parameters.stiff_modes(float(mass)).items():
            if rate > 0 and (worst is None or STABILITY_LIMIT / rate < worst[0]):
                worst = (STABILITY_LIMIT / rate, cylinder, mode, float(mass))
    assert worst is not None  # a rig has cylinders, each with an oil column at a positive rate
    limit, cylinder, mode, mass = worst
    if cfg.sim.dt > limit:
        keys = set_by(cfg, cylinder.actuator, MODE_FIELDS[mode], cylinder.parameters)
        mass_note = f" on its {mass:.3g} kg moving mass" if mode == "oil column" else ""
        steps = math.ceil(period / limit - 1e-9)
        raise ConfigError(
            f"sim.dt={cfg.sim.dt}: past the stability limit {limit:.3g} s of {cylinder.actuator}'s "
            f"{mode}{mass_note} (set by {keys}); shorten sim.dt (e.g. {period / steps:g}) or change those"
        )


def _check_trace_memory(cfg: DictConfig, rig) -> None:
    """The run keeps every physics step of trial 0 (its figure): refuse a protocol whose trace cannot fit."""

    from hydromj.records import TraceRecorder  # start-up: the run loop's records only when the trace is sized

    phases = {"task.baseline_s": float(cfg.task.baseline_s)}
    if cfg.learn.enabled:
        phases.update({"task.learn_s": float(cfg.task.learn_s), "task.exploit_s": float(cfg.task.exploit_s)})
    per_step = TraceRecorder.bytes_per_sample(rig.n_rams, len(rig.springs), rig.n_cylinders)
    need = sum(phases.values()) / float(cfg.sim.dt) * per_step
    try:
        available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        return
    if need > 0.25 * available:
        key = max(phases, key=lambda k: phases[k])
        longest = 0.25 * available / per_step * float(cfg.sim.dt)
        raise ConfigError(
            f"{key}={phases[key]:g}: the run keeps every physics step of trial 0 for its figure, about "
            f"{need / 2**30:.3g} GiB of {available / 2**30:.1f} GiB available; at most {longest:.3g} s "
            f"of protocol at sim.dt={cfg.sim.dt}"
        )


def _validate_learning(cfg: DictConfig, period: float) -> None:
    from hydromj.agents.reward import REWARD_SHAPES  # start-up: each agent module only when that agent is built
    from hydromj.agents.safety import SAFETY_RULES  # start-up: each agent module only when that agent is built

    if cfg.learn.safety not in SAFETY_RULES:
        raise ConfigError(f"learn.safety={cfg.learn.safety}: allowed: {', '.join(SAFETY_RULES)}")
    if cfg.reward.shape not in REWARD_SHAPES:
        raise ConfigError(f"reward.shape={cfg.reward.shape}: allowed: {', '.join(REWARD_SHAPES)}")
    srv_settings(cfg).validate()
    for key in (
        "reward.max_force",
        "learn.rollback_window_s",
        "learn.rollback_trigger",
        "comm.gamma",
        "comm.penalty_cap",
        "record.rate_hz",
    ):
        _positive(cfg, key)
    if not 0.0 <= cfg.comm.drop_prob < 1.0:
        raise ConfigError(f"comm.drop_prob={cfg.comm.drop_prob}: must be in [0, 1)")
    from hydromj.agents.comm import TOPOLOGIES  # start-up: each agent module only when that agent is built

    if cfg.comm.topology not in TOPOLOGIES:
        raise ConfigError(f"comm.topology={cfg.comm.topology}: allowed: {', '.join(TOPOLOGIES)}")
    if cfg.comm.period_s is not None:
        ratio = cfg.comm.period_s / period
        if not (math.isfinite(ratio) and round(ratio) >= 1 and abs(ratio - round(ratio)) <= 1e-6 * ratio):
            raise ConfigError(
                f"comm.period_s={cfg.comm.period_s}: must be a whole multiple (1, 2, ...) of the learning "
                f"period 1/learn.rate_hz = {period:g} s, e.g. {period:g} or {2 * period:g}"
            )
    message_period = period if cfg.comm.period_s is None else float(cfg.comm.period_s)
    if not (math.isfinite(cfg.comm.timeout_s) and cfg.comm.timeout_s > message_period):
        which = "1/learn.rate_hz" if cfg.comm.period_s is None else "comm.period_s"
        raise ConfigError(
            f"comm.timeout_s={cfg.comm.timeout_s}: must be a number > the message period {which} = {message_period:g} s"
        )
    ratio = (1.0 / cfg.record.rate_hz) / cfg.sim.dt
    if abs(ratio - round(ratio)) > 1e-6 * ratio or round(ratio) < 1:
        raise ConfigError(f"record.rate_hz={cfg.record.rate_hz}: its period must be a multiple of sim.dt={cfg.sim.dt}")
    # Checked with render=false too: a bad value is reported where it is typed, not on a later run.
    if (
        cfg.video.width % 2
        or cfg.video.height % 2
        or not 16 <= cfg.video.width <= 8192
        or not 16 <= cfg.video.height <= 8192
    ):
        raise ConfigError(f"video.width={cfg.video.width}, video.height={cfg.video.height}: even numbers in [16, 8192]")
    for key in ("video.fps", "video.playback_speed"):
        _positive(cfg, key)
    if cfg.record.trials < 0:
        raise ConfigError(f"record.trials={cfg.record.trials}: must be >= 0")
    try:
        spec = get_spec(str(cfg.agent))
    except ValueError as exc:
        raise ConfigError(str(exc)) from None

    duration = float(cfg.task.baseline_s + (cfg.task.learn_s + cfg.task.exploit_s if cfg.learn.enabled else 0.0))
    faults.check(
        cfg,
        n_agents=n_agents(cfg),
        n_cylinders=len(cylinder_names(cfg)),
        duration_s=duration,
        learning_agent=spec.learns_online and bool(cfg.learn.enabled),
        learning_agents=[s.name for s in specs() if s.learns_online],
        null_margin_V=min(p.max_command - abs(p.null_bias) for p in ram_parameters(cfg)),
    )
    admittance_settings(cfg).validate()
    if spec.policy_suffix is not None:
        if cfg.init_from is None or not Path(str(cfg.init_from)).expanduser().is_file():
            raise ConfigError(
                f"init_from={cfg.init_from}: agent={cfg.agent} needs a saved policy file ({spec.policy_suffix})"
            )
    elif cfg.init_from is not None and not spec.loads_checkpoint:
        loaders = [s.name for s in specs() if s.loads_checkpoint or s.policy_suffix is not None]
        raise ConfigError(
            f"init_from={cfg.init_from}: agent={cfg.agent} has nothing to load "
            f"(allowed with agent={', '.join(loaders)})"
        )
    elif cfg.init_from is not None:
        from hydromj.checkpoint import check_compatible  # start-up: torch only when weights are loaded

        try:
            check_compatible(
                cfg.init_from,
                n_trials=int(cfg.trials),
                n_rams=n_agents(cfg),
                hidden_control=int(cfg.learn.hidden_control),
                hidden_estimator=int(cfg.learn.hidden_estimator),
            )
        except (FileNotFoundError, ValueError) as exc:
            raise ConfigError(str(exc)) from None


def check_reference_in_stroke(cfg: DictConfig, rig) -> None:
    """Reject a plan that leaves any cylinder's stroke [0, L] (or an arm's reach)."""

    from hydromj.reference import (  # start-up: the profiles only when a plan is checked
        check_task_arguments,
        get_profile,
    )

    profile = get_profile(cfg.task.profile)
    try:
        check_task_arguments(cast(dict, OmegaConf.to_container(cfg.task)))
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    duration = float(cfg.task.baseline_s + cfg.task.learn_s + cfg.task.exploit_s)
    times = np.arange(0.0, duration + cfg.sim.dt, 1e-3 if duration < 600 else duration / 6e5)
    try:
        plan = profile(times, **profile_arguments(cfg, rig))
        stroke = rig.kinematics.cylinder_references(plan, np.zeros((1, rig.n_rams)))[:, 0]
    except ValueError as exc:
        raise ConfigError(f"task: {exc} (check task.amplitude / task.centre / task.offsets)") from None
    for r, cylinder in enumerate(rig.cylinders):
        lo, hi = stroke[:, r].min(), stroke[:, r].max()
        if lo < 0 or hi > cylinder.parameters.stroke:
            kind = get_kind(rig.kind)
            who, where = kind.actuator_label(r, cylinder.actuator), kind.plan_keys
            raise ConfigError(
                f"task: {who} reference spans stroke [{lo:.3f}, {hi:.3f}] m, outside its stroke "
                f"{parameter_key(cfg, cylinder.actuator, 'stroke')}={cylinder.parameters.stroke:g} m "
                f"(check task.amplitude / {where})"
            )
