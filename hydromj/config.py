"""Typed, locked run configuration (Hydra structured configs) and its checks.

Every key a user can set on the command line is a field below; Hydra rejects
unknown keys and wrong types, and :func:`validate` rejects values that are
typed right but physically wrong. Either way the user sees one line naming the
key and what is allowed (:class:`ConfigError`).
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Optional

from omegaconf import DictConfig, OmegaConf

from hydromj import paths
from hydromj.agents.settings import SRVSettings
from hydromj.faults import FaultsConfig
from hydromj.hydraulics.parameters import RamParameters
from hydromj.hydraulics.supply import SupplyParameters


class ConfigError(ValueError):
    """A configuration value that is not allowed; ``str()`` is one line."""


MAX_RAMS = 16
"""Most rams a rig may have (a chain of 15 springs)."""
MAX_SUBSTEPS = 10_000
"""Most physics steps per control period (sim.dt >= 1 us at the paper's 100 Hz)."""
MAX_HIDDEN = 1000
"""Most neurons in a hidden layer of the SRV networks (the paper's sweep goes to 24)."""
PHASES = ("baseline", "learning", "exploit")


@dataclass
class TaskConfig:
    """Reference profile and protocol phases (a YAML file in ``tasks/``)."""

    name: str = "sine"
    profile: str = "sine"
    amplitude: float = 0.2
    """Sine amplitude [m] (Eqs. 11-12: 200 mm)."""
    frequency_hz: float = 0.25
    """Sine frequency [Hz] (0.5 pi rad/s)."""
    offsets: Optional[list[float]] = None
    """Absolute centre of each ram's reference [m], one per ram; None: the rig's rest positions."""
    baseline_s: float = 10.0
    """P control only [s]; with ``learn=false`` the whole run."""
    learn_s: float = 30.0
    """Learning [s]."""
    exploit_s: float = 10.0
    """Learned behaviour without weight updates [s]."""
    centre: Optional[list[float]] = None
    """carry profiles: the object's centre (x, z) [m]; None: the arm rig's rest pose."""
    lift: float = 0.0
    """carry: vertical amplitude of the object's path [m]."""
    tilt: float = 0.0
    """carry: amplitude of the object's axis angle [rad]."""
    phase_order: list[str] = field(default_factory=lambda: ["baseline", "learning", "exploit"])
    """Order of the phases after the baseline (stop-start: exploit before more learning)."""
    waypoints: list[Any] = field(default_factory=list)
    """stopstart profile: positions relative to ``offsets`` [m], visited cyclically; carry_stopstart:
    object poses [dx, dz, dphi] relative to ``centre`` [m, m, rad]."""
    move_s: list[float] = field(default_factory=list)
    """stopstart: duration of the minimum-jerk move from waypoint i to i + 1 [s]."""
    dwell_s: list[float] = field(default_factory=list)
    """stopstart: dwell at waypoint i before moving on [s]."""


@dataclass
class ObjectConfig:
    """The held object: N - 1 springs in series, each F = k (x_{j+1} - x_j - l), tension positive (Eq. 10)."""

    stiffness: float = 3000.0
    """k [N/m] of each spring (Sec. 4.1: 3.0 kN/m); with ``tension_stiffness`` set, the bank resisting compression."""
    free_length: float = 0.12
    """l [m] of each spring (Sec. 4.1: 120 mm)."""
    tension_stiffness: Optional[float] = None
    """[N/m] of the bank resisting tension (two spring banks, Sec. 5.1); default: ``stiffness``."""


@dataclass
class RigConfig:
    """Which rig (a YAML in ``rigs/``): N rams on a chain of springs, built from an MJCF base model.

    Ram i grips node i, which rests at ``first_node_x + (i - 1) object.free_length``;
    mountings alternate (+x, -x, +x, ...); each ram's base sits where its own
    stroke reads ``node_stroke`` at rest (see ``hydromj.rig``).
    """

    name: str = "simulation"
    kind: str = "rams"
    """rams: N rams on a chain of springs (``hydromj.rig``) | arms: two hydraulic arms carrying a bar (``hydromj.arms``)."""
    xml: str = "rig.xml"
    """Base MJCF in ``assets/``."""
    n_rams: int = 2
    """N: rams holding the object (N - 1 springs)."""
    first_node_x: float = 0.24
    """x of node 1 at rest [m] (Eq. 11: the sine's centre, 240 mm)."""
    node_stroke: list[float] = field(default_factory=lambda: [0.24])
    """Each ram's own stroke at rest [m]: one value for all rams, or one per ram."""
    cylinders: Dict[str, Any] = field(default_factory=dict)
    """Per-cylinder overrides of ``hydraulics.*``, keyed by actuator name (``ram2_cylinder: {spool_gain: ...}``);
    a key also applies to every actuator whose name ends with ``_<key>`` (``boom_cylinder`` sets both arms'
    boom cylinders), the exact name last."""
    agents: str = "arms"
    """arms: one learner per arm, correcting its grasp along the bar | cylinders: one per cylinder (comparison)."""
    base_distance: float = 2.7
    """arms: x of arm 2's base [m] (arm 1's is at 0)."""
    grasp_height: float = 0.3
    """arms: height of the carried bar at rest [m]."""


@dataclass
class SensorConfig:
    """What each ram's computer measures."""

    load_cell_filter_rad_s: Optional[float] = None
    """Critically damped low-pass with two real poles at -this [rad/s] on the load
    cell (Sec. 5.1: 25); None: the raw load cell."""
    encoder_resolution: float = 0.0
    """Position quantisation of the encoders [m]; 0: exact."""
    load_cell_noise: float = 0.0
    """Standard deviation [N] of white noise on each load-cell sample (per physics step); 0: none.
    Trial i draws it from its own stream (seed, i); applied before the ADC and the filter."""
    load_cell_resolution: float = 0.0
    """Quantisation of the load-cell reading by its ADC [N] (after the noise, before the filter); 0: exact."""


@dataclass
class ImperfectionConfig:
    """Real-rig imperfections (Sec. 5.2.1: the mean force drifts; the PCs start apart)."""

    start_skew_s: list[float] = field(default_factory=list)
    """Per ram: its reference starts this much later [s] (empty: none)."""
    encoder_bias: list[float] = field(default_factory=list)
    """Per ram: constant error of the position reading in its own stroke frame [m] (empty: none)."""
    encoder_drift: list[float] = field(default_factory=list)
    """Per ram: drift of the position reading in its own stroke frame [m/s] (empty: none)."""
    encoder_slip: list[float] = field(default_factory=list)
    """Per ram: error of the position reading per metre of stroke travelled, in either direction [m/m]
    (a slipping cable or wheel: it grows while the ram moves and stays put while it dwells; empty: none)."""


def _mirror(source: type, exclude: tuple[str, ...] = ()) -> list[tuple[str, type, Any]]:
    """Config fields copying a frozen parameter dataclass (one source of truth)."""
    return [
        (f.name, type(f.default), field(default=f.default))
        for f in dataclasses.fields(source)
        if f.name not in exclude
    ]


SupplyConfig = dataclasses.make_dataclass("SupplyConfig", _mirror(SupplyParameters))
SupplyConfig.__doc__ = ("Each rig's power unit, shared by its cylinders (see hydromj.hydraulics.supply); "
                        "default pump_flow=inf: the paper's ideal supply at hydraulics.supply_pressure.")

# The loop gain of RamParameters is control.kp.
HydraulicsConfig = dataclasses.make_dataclass("HydraulicsConfig", _mirror(RamParameters, exclude=("proportional_gain",)))
HydraulicsConfig.__doc__ = "Valve and cylinder parameters [SI]; defaults: paper Table 1 (see RamParameters)."


@dataclass
class ControlConfig:
    """Position loop u = K_p (x_ref + dx - x) (Eq. 1g)."""

    kp: float = 250.0
    """K_p [V/m] (Table 1)."""


@dataclass
class SimConfig:
    """Integration."""

    dt: float = 0.001
    """Physics step [s] (Sec. 4.1: RK4 at 1 ms). Must divide the learning period."""


LearnConfig = dataclasses.make_dataclass(
    "LearnConfig",
    [
        ("enabled", bool, field(default=True)),
        ("rate_hz", float, field(default=100.0)),
        *_mirror(SRVSettings),
        ("exploit_noise", bool, field(default=True)),
        ("safety", str, field(default="rollback")),
        ("rollback_window_s", float, field(default=1.0)),
        ("rollback_trigger", float, field(default=0.5)),
    ],
)
LearnConfig.__doc__ = """Online SRV learning of trajectory corrections (paper Sec. 3-4).

    enabled: ``learn=false`` runs P control only for ``task.baseline_s``.
    rate_hz: learning (and control-period) rate [Hz] (Sec. 4.1: 100 Hz).
    hidden_control ... input_scale: the SRV constants, see ``hydromj.agents.srv.SRVSettings``.
    exploit_noise: keep sampling N(mu, sigma) while exploiting (Eq. 4 makes sigma
      small once r_hat is high); false uses dx = mu.
    safety: none | reinit (the paper's rule, Sec. 5.2.2, at F_max) | rollback (to
      the last good weights); see ``hydromj.agents.safety``.
    rollback_window_s: weights are kept as good after a window this long [s]
      whose max |F| stayed below the trial's P-only baseline peak.
    rollback_trigger: restore when |F| >= rollback_trigger * reward.max_force.
"""


@dataclass
class RewardConfig:
    """Reinforcement r(|F|) of Fig. 4."""

    shape: str = "sqrt"
    """sqrt: 1 - sqrt(|F|/F_max) | piecewise: through (0,1), (2 N,0.8), (10 N,0.5), (F_max,0) | linear."""
    max_force: float = 100.0
    """F_max [N] (Sec. 4.1: 100 N); also the runaway threshold."""


@dataclass
class CommConfig:
    """Periodic exchange of position errors between rams (Sec. 4.3)."""

    enabled: bool = False
    gamma: float = 0.025
    """Penalty scale [1/mm] of Eqs. 14-15."""
    penalty_cap: float = 0.5
    """Each penalty is capped at this value."""
    period_s: Optional[float] = None
    """Time between messages [s]; default: every learning instant."""
    drop_prob: float = 0.0
    """Probability that a message is lost (the receiver keeps the last one)."""
    topology: str = "all"
    """Who hears whom: all (every ram hears every other) | neighbours (the rams on either side of its node)."""
    timeout_s: float = 0.25
    """A ram ignores a sender whose newest message is older than this [s] (a silent neighbour), and learns
    on its own reward meanwhile; must exceed the message period."""


@dataclass
class AdmittanceConfig:
    """The admittance comparator (``agent=admittance``): dx_i = -s_i K_f F_i / (tau s + 1) on ram i's own cell."""

    gain: float = 0.0256
    """K_f [m/N] (tuned by ``scripts/tune_admittance.py`` on seed 1000: the best with a gain margin of 2)."""
    time_constant_s: float = 0.1
    """tau [s] of the first-order force filter (0: no filter; tuned with the gain)."""


@dataclass
class RecordConfig:
    """What a run records besides its metrics."""

    mcap: bool = True
    """Write ``recording.mcap`` (JSON messages with JSON schemas, for Foxglove)."""
    rate_hz: float = 100.0
    """Sample rate of the recording [Hz]; its period must be a multiple of sim.dt."""
    trials: int = 1
    """Record the first this many trials."""


@dataclass
class VideoConfig:
    """The MP4 of ``render=true`` (trial 0; hydromj.render.VideoRecorder)."""

    fps: float = 25.0
    """Target frame rate [1/s]."""
    width: int = 640
    height: int = 480
    playback_speed: float = 1.0
    """Video time per simulated time."""
    camera: str = "front"


@dataclass
class TrainConfig:
    """``python -m hydromj.train`` configuration."""

    defaults: list[Any] = field(default_factory=lambda: ["_self_", {"rig": "simulation"}, {"task": "sine"}])
    rig: RigConfig = field(default_factory=RigConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    object: ObjectConfig = field(default_factory=ObjectConfig)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    imperfections: ImperfectionConfig = field(default_factory=ImperfectionConfig)
    hydraulics: Any = field(default_factory=HydraulicsConfig)
    supply: Any = field(default_factory=SupplyConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    learn: LearnConfig = field(default_factory=LearnConfig)
    agent: str = "srv"
    """Who chooses the corrections in the learning and exploit phases (``hydromj.agents.registry``):
    srv (the paper's learners) | p_only | admittance | oracle | ppo | sac (a trained policy: init_from=PATH.zip)."""
    admittance: AdmittanceConfig = field(default_factory=AdmittanceConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    comm: CommConfig = field(default_factory=CommConfig)
    record: RecordConfig = field(default_factory=RecordConfig)
    faults: FaultsConfig = field(default_factory=FaultsConfig)
    """Scheduled rig faults (``hydromj.faults``): ``faults.<kind>.enabled=true`` and its window."""
    seed: int = 0
    """Root seed; trial i uses streams derived from (seed, i)."""
    trials: int = 1
    """Independent rigs run batched in one process."""
    outdir: Optional[str] = None
    """Results folder; ``outputs/<task>-<time>`` in the cwd by default."""
    init_from: Optional[str] = None
    """Start the learners from this checkpoint (a run folder or its checkpoint.pt)."""
    render: bool = False
    """Write ``video.mp4`` of trial 0 (off-screen: MUJOCO_GL=egl, else osmesa)."""
    video: VideoConfig = field(default_factory=VideoConfig)


@dataclass
class StudySpec:
    """A Monte Carlo study (``python -m hydromj.study study=NAME``): a YAML in ``studies/``."""

    name: str = "fig6"
    metric_phase: str = "exploit"
    """Phase whose per-trial metrics the figure shows (exploit | learning | baseline)."""
    figure: str = "scatter"
    """scatter: per-trial rms F and c1 (Figs. 6, 8) | sweep: rms reduction vs the swept value |
    table: one row per condition (``table.md`` and a bar chart of rms force, peaks, runaways, interventions)."""
    sweep_keys: list[str] = field(default_factory=list)
    """Config keys set together to each of ``sweep_values`` (one condition each)."""
    sweep_values: list[Any] = field(default_factory=list)
    sweep_label: str = ""
    """Axis label of the swept value."""
    conditions: Dict[str, Any] = field(default_factory=dict)
    """Named conditions instead of a sweep: ``label -> {config key: value, ...}`` (e.g. one per fault)."""
    block_trials: int = 125
    """Trials run together as one batch: the unit of work, of resume and of chunks.
    Larger blocks spread the learners' per-instant overhead over more trials;
    125 gives a 500-trial study 4 blocks, 2 per core."""
    workers: int = 2
    """Processes sharing the blocks on this machine."""
    chunk: Optional[int] = None
    """Compute only the blocks whose index % n_chunks == chunk (one job of a multirun)."""
    n_chunks: int = 1
    traces: list[int] = field(default_factory=list)
    """Global trial indices (of the first condition) whose full time series are kept and plotted."""


@dataclass
class StudyConfig(TrainConfig):
    """``python -m hydromj.study`` configuration: a run config plus the study."""

    defaults: list[Any] = field(default_factory=lambda: ["_self_", {"rig": "simulation"}, {"task": "sine"}, {"study": "fig6"}])
    study: StudySpec = field(default_factory=StudySpec)


@dataclass
class NetConfig:
    """Added impairments of the UDP links between learner processes (``python -m hydromj.deploy``)."""

    loss: float = 0.0
    """Probability that a message between learners is lost, in [0, 1)."""
    delay_s: float = 0.0
    """Added delay of every message [s]."""
    jitter_s: float = 0.0
    """Extra delay, uniform in [0, jitter_s] per message [s]."""


@dataclass
class DeploySettings:
    """One physics process and one learner process per ram, over UDP (``hydromj.deploy``)."""

    mode: str = "lockstep"
    """lockstep: the physics waits for every learner each instant (reproducible, as fast as the slowest
    learner) | realtime: the physics is paced in real time and uses the newest correction it has."""
    host: str = "127.0.0.1"
    """Address of the physics process's socket (loopback by default)."""
    port: int = 0
    """Its UDP port (0: any free one)."""
    learner_host: str = "127.0.0.1"
    """Address the learner processes bind."""
    learner_ports: list[int] = field(default_factory=list)
    """One UDP port per ram (empty: any free ones)."""
    timeout_s: float = 1.0
    """A learner silent this long is lost: its ram is held on P control for the rest of the run. The
    learners stop when the physics process has been silent this long (``start_timeout_s`` before its
    first heartbeat)."""
    act_budget_s: float = 0.008
    """realtime: how long the physics waits in each control period for the corrections of that instant [s];
    a correction arriving later is used from the next period."""
    message_wait_s: float = 0.003
    """realtime: how long a learner waits for its peers' messages of the same instant before it computes
    its penalty from what it holds [s] (lock step waits for them, up to half of ``timeout_s``)."""
    start_timeout_s: float = 120.0
    """How long the start handshake may take (the learner processes import torch) [s]."""
    max_correction_m: float = 0.1
    """Largest |correction| the physics applies [m]; a learner's correction beyond it (or non-finite) is
    refused: that ram holds its last valid correction (counted, ``deploy.refused_corrections``). SRV runs
    of task=sine reach rms 3 mm, per-trial peaks of 8 mm (median) and at most 59 mm in 1,840 trials."""
    key: Optional[str] = None
    """Shared secret: every datagram carries an HMAC-SHA256 tag under it, and an untagged or wrongly tagged
    one is dropped. None: the ``HYDROMJ_DEPLOY_KEY`` environment variable, else no tags. Written to the
    outputs as ``***``."""


@dataclass
class DeployConfig(TrainConfig):
    """``python -m hydromj.deploy`` configuration: a run config plus the deployment."""

    deploy: DeploySettings = field(default_factory=DeploySettings)
    net: NetConfig = field(default_factory=NetConfig)


@dataclass(frozen=True)
class Leaf:
    """One key a user can set: its dotted name, declared type and default."""

    key: str
    type: Any
    """The declared type (``float``, ``Optional[list[int]]``, ...)."""
    default: Any


def schema_leaves(config_name: str = "train") -> list[Leaf]:
    """Every leaf key of an app's schema (``train``, ``study_app``, ``deploy_app``), in declaration order.

    Open mappings (``rig.cylinders``, ``study.conditions``) are leaves of type
    ``Dict[str, Any]``: their keys are the user's.
    """
    import typing

    def walk(cls: type, prefix: str) -> list[Leaf]:
        hints = typing.get_type_hints(cls)
        out: list[Leaf] = []
        for f in dataclasses.fields(cls):
            if f.name == "defaults":
                continue
            default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
            if dataclasses.is_dataclass(default):
                out += walk(type(default), f"{prefix}{f.name}.")
            else:
                out.append(Leaf(prefix + f.name, hints[f.name], default))
        return out

    return walk(globals()[_APPS[config_name]], "")


# `learn=false` and `comm=true` are shorthands for the `enabled` switch.
_SWITCHES = ("learn", "comm")
# Keys under these mappings are the user's (actuator names): an override may add one.
_OPEN_MAPPINGS = ("rig.cylinders.",)


_APPS = {"train": "TrainConfig", "study_app": "StudyConfig", "deploy_app": "DeployConfig"}
_registered: set[str] = set()


def _register(config_name: str) -> None:
    """Put the app schema ``config_name`` and every shipped rig, task and study into Hydra's store (once per process)."""
    from hydra.core.config_store import ConfigStore

    store = ConfigStore.instance()
    if config_name in _APPS and config_name not in _registered:
        store.store(name=config_name, node=globals()[_APPS[config_name]])
        _registered.add(config_name)
    if "groups" in _registered:
        return
    # Rigs, tasks and studies may set any key (a task can change the object), so
    # they are global packages; each sets at least its own node.
    for group, folder in (("rig", paths.rigs_dir()), ("task", paths.tasks_dir()), ("study", paths.studies_dir())):
        for path in sorted(folder.glob("*.yaml")):
            store.store(group=group, name=path.stem, node=OmegaConf.load(path), package="_global_")
    _registered.add("groups")


def available_tasks() -> list[str]:
    """Names of the shipped task configs."""
    return sorted(p.stem for p in paths.tasks_dir().glob("*.yaml"))


def available_rigs() -> list[str]:
    """Names of the shipped rig configs."""
    return sorted(p.stem for p in paths.rigs_dir().glob("*.yaml"))


def available_studies() -> list[str]:
    """Names of the shipped study configs."""
    return sorted(p.stem for p in paths.studies_dir().glob("*.yaml"))


def _expand_switches(overrides: list[str]) -> list[str]:
    out = []
    for item in overrides:
        match = re.fullmatch(r"(\w+)=(.*)", item)
        if match and match.group(1) in _SWITCHES:
            item = f"{match.group(1)}.enabled={match.group(2)}"
        if item.startswith(_OPEN_MAPPINGS):
            item = "++" + item
        out.append(item)
    return out


def _describe(exc: BaseException) -> str:
    """Turn a Hydra/OmegaConf composition error into one line."""
    from hydra.errors import MissingConfigException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException, ValidationError

    chain = []
    while exc is not None:
        chain.append(exc)
        exc = exc.__cause__ or exc.__context__
    for err in chain:
        if isinstance(err, MissingConfigException):
            text = str(err)
            match = re.search(r"Could not find '(\w+)/([^']*)'", text)
            if match and match.group(1) == "task":
                return f"task={match.group(2)}: unknown task; allowed: {', '.join(available_tasks())}"
            if match and match.group(1) == "rig":
                return f"rig={match.group(2)}: unknown rig; allowed: {', '.join(available_rigs())}"
            if match and match.group(1) == "study":
                return f"study={match.group(2)}: unknown study; allowed: {', '.join(available_studies())}"
            return text.splitlines()[0]
    for err in chain:
        if isinstance(err, ValidationError):
            key = str(getattr(err, "full_key", "") or "?")
            short = key[: -len(".enabled")] if key.endswith(".enabled") and key[:-8] in _SWITCHES else key
            value = getattr(err, "value", None)
            if "Boolean" in str(err) or "bool" in str(err):
                return f"{short}={value}: allowed: true, false"
            match = re.search(r"to (\w+)", str(err))
            node_type = match.group(1) if match else "the declared type"
            return f"{short}={value}: not a valid {node_type.lower()}"
        if isinstance(err, (ConfigKeyError, ConfigAttributeError)):
            key = str(getattr(err, "full_key", "") or "")
            if not key:
                match = re.search(r"Key '([^']+)'", str(err))
                key = match.group(1) if match else str(err).splitlines()[0]
            parent = getattr(err, "object_type", None)
            allowed = (
                [f.name for f in dataclasses.fields(parent) if f.name != "defaults"]
                if parent is not None and dataclasses.is_dataclass(parent)
                else []
            )
            where = f"keys of {key.rsplit('.', 1)[0]}" if "." in key else "top-level keys"
            return f"{key}: unknown key; allowed {where}: {', '.join(allowed)}"
    for err in chain:
        if isinstance(err, OmegaConfBaseException):
            return str(err).splitlines()[0]
    return str(chain[0]).splitlines()[0]


def compose(overrides: list[str], config_name: str = "train") -> DictConfig:
    """Build the run config from command-line style ``key=value`` overrides.

    Args:
      overrides: ``key=value`` strings as on the command line.
      config_name: ``train`` (a run), ``study_app`` (a study) or ``deploy_app`` (a deployment).

    Raises:
      ConfigError: with a one-line message naming the key and allowed values.
    """
    from hydra import compose as hydra_compose
    from hydra import initialize
    from hydra.core.global_hydra import GlobalHydra

    _register(config_name)
    GlobalHydra.instance().clear()
    try:
        with initialize(version_base=None, config_path=None):
            cfg = hydra_compose(config_name=config_name, overrides=_expand_switches(list(overrides)))
    except Exception as exc:  # Hydra's errors come in many classes
        raise ConfigError(_describe(exc)) from None
    OmegaConf.set_readonly(cfg, True)
    validate(cfg)
    return cfg


def n_rams(cfg: DictConfig) -> int:
    """Agents of the configured rig: its rams, its arms, or (``rig.agents=cylinders``) an arm rig's six cylinders."""
    if cfg.rig.kind == "arms" and cfg.rig.agents == "cylinders":
        return 6
    return int(cfg.rig.n_rams)


RIG_KINDS = ("rams", "arms")


def cylinder_names(cfg: DictConfig) -> list[str]:
    """Actuator names of the rig's cylinders, ram 1 (or arm 1's boom) first."""
    if cfg.rig.kind == "arms":
        from hydromj.arms import cylinder_names as arm_cylinders

        return arm_cylinders()
    return [f"ram{i + 1}_cylinder" for i in range(n_rams(cfg))]


def shared_parameters(cfg: DictConfig) -> RamParameters:
    """The parameters every cylinder starts from: ``hydraulics.*`` and ``control.kp``."""
    return RamParameters(**OmegaConf.to_container(cfg.hydraulics), proportional_gain=float(cfg.control.kp))


def ram_parameters(cfg: DictConfig) -> list[RamParameters]:
    """Per-cylinder hydraulic parameters: :func:`shared_parameters`, then ``rig.cylinders.<actuator>``."""
    shared = shared_parameters(cfg)
    names = cylinder_names(cfg)
    overrides = dict(OmegaConf.to_container(cfg.rig.cylinders) or {})
    unknown = [key for key in overrides if not any(n == key or n.endswith("_" + key) for n in names)]
    if unknown:
        raise ConfigError(f"rig.cylinders.{sorted(unknown)[0]}: no such cylinder; allowed: {', '.join(names)}")
    known = {f.name for f in dataclasses.fields(RamParameters)}
    for key, extra in overrides.items():
        bad = set(extra or {}) - known
        if bad:
            raise ConfigError(f"rig.cylinders.{key}.{sorted(bad)[0]}: unknown; allowed: {', '.join(sorted(known))}")
    out = []
    for name in names:
        values: dict = {}
        for key in sorted((k for k in overrides if name.endswith("_" + k)), key=len):  # kinds first
            values.update(overrides[key] or {})
        values.update(overrides.get(name) or {})
        out.append(dataclasses.replace(shared, **{k: _number(parameter_key(cfg, name, k), v) for k, v in values.items()}))
    return out


def _number(key: str, value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{key}={value}: not a valid float") from None


def parameter_key(cfg: DictConfig, cylinder: str, field_name: str) -> str:
    """The key that sets ``field_name`` of cylinder ``cylinder``: its most specific ``rig.cylinders`` entry,
    else ``control.kp`` (the loop gain) or ``hydraulics.<field>``."""
    overrides = OmegaConf.to_container(cfg.rig.cylinders) or {}
    entries = [k for k in overrides if (k == cylinder or cylinder.endswith("_" + k)) and field_name in (overrides[k] or {})]
    if entries:
        return f"rig.cylinders.{max(entries, key=lambda k: (k == cylinder, len(k)))}.{field_name}"
    return "control.kp" if field_name == "proportional_gain" else f"hydraulics.{field_name}"


def _set_by(cfg: DictConfig, cylinder: str, fields: tuple[str, ...], prm: RamParameters) -> str:
    """The keys (with values) among ``fields`` that differ from Table 1 for ``cylinder``, else all of them."""
    table1 = RamParameters()
    changed = [f for f in fields if getattr(prm, f) != getattr(table1, f)]
    return ", ".join(f"{parameter_key(cfg, cylinder, f)}={getattr(prm, f):g}" for f in (changed or fields))


def supply_parameters(cfg: DictConfig) -> SupplyParameters:
    """The rig's power unit (``supply.*``)."""
    return SupplyParameters(**{k: float(v) for k, v in OmegaConf.to_container(cfg.supply).items()})


def rig_xml(cfg: DictConfig):
    """Path of the rig's base MJCF (``rig.xml`` in ``assets/``)."""
    path = paths.assets_dir() / str(cfg.rig.xml)
    if not path.is_file():
        raise ConfigError(f"rig.xml={cfg.rig.xml}: no such model in {paths.assets_dir()}")
    return path


def rig_description(cfg: DictConfig):
    """The typed rig of a run config (:class:`hydromj.rig.RigDescription`), built once at the edge."""
    from hydromj.rig import SpringObject, build_ram_rig

    spring = SpringObject(
        stiffness=float(cfg.object.stiffness),
        free_length=float(cfg.object.free_length),
        tension_stiffness=None if cfg.object.tension_stiffness is None else float(cfg.object.tension_stiffness),
    )
    if cfg.rig.kind not in RIG_KINDS:
        raise ConfigError(f"rig.kind={cfg.rig.kind}: allowed: {', '.join(RIG_KINDS)}")
    try:
        if cfg.rig.kind == "arms":
            from hydromj.arms import build_two_arms, per_cylinder_agents

            rig = build_two_arms(parameters=ram_parameters(cfg), spring=spring,
                                 base_distance=float(cfg.rig.base_distance), grasp_height=float(cfg.rig.grasp_height),
                                 name=str(cfg.rig.name), xml_path=rig_xml(cfg))
            rig = per_cylinder_agents(rig) if cfg.rig.agents == "cylinders" else rig
        else:
            rig = build_ram_rig(parameters=ram_parameters(cfg), spring=spring, first_node_x=float(cfg.rig.first_node_x),
                                node_stroke=[float(v) for v in cfg.rig.node_stroke], name=str(cfg.rig.name),
                                xml_path=rig_xml(cfg))
        return dataclasses.replace(rig, supply=supply_parameters(cfg))
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(str(exc)) from None


def per_cylinder(cfg: DictConfig, key: str, rig) -> list[float]:
    """``imperfections.<key>`` as one value per cylinder (an empty list: zeros)."""
    values = [float(v) for v in cfg.imperfections[key]]
    return values or [0.0] * rig.n_cylinders


def reference_offsets(cfg: DictConfig, home) -> list[float]:
    """Each ram's reference centre [m]: ``task.offsets``, or the rig's rest positions."""
    return [float(v) for v in (cfg.task.offsets if cfg.task.offsets is not None else home)]


def profile_arguments(cfg: DictConfig, rig) -> dict:
    """Keyword arguments of the task's reference profile, with the rig's rest pose where the task leaves it open.

    A ram rig's plan centres on each ram's rest position (``task.offsets``); an
    arm rig's on the object's rest pose (``task.centre``).
    """
    args = OmegaConf.to_container(cfg.task)
    if rig.kind == "arms":
        if args.get("centre") is None:
            args["centre"] = [float(rig.home[0]), float(rig.home[1])]
    else:
        args["offsets"] = reference_offsets(cfg, rig.home)
    return args


def learning_period(cfg: DictConfig) -> float:
    """Control/learning period [s]."""
    return 1.0 / float(cfg.learn.rate_hz)


def substeps(cfg: DictConfig) -> int:
    """Physics steps per control period (checked to be an integer)."""
    return int(round(learning_period(cfg) / float(cfg.sim.dt)))


def _positive(cfg: DictConfig, key: str) -> None:
    value = OmegaConf.select(cfg, key)
    if value is None or not math.isfinite(value) or value <= 0:
        raise ConfigError(f"{key}={value}: must be a number > 0")


def validate(cfg: DictConfig) -> None:
    """Check values that are typed right but not allowed; raise ConfigError."""
    from hydromj.reference import PROFILES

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
    n = n_rams(cfg)
    if cfg.rig.kind not in RIG_KINDS:
        raise ConfigError(f"rig.kind={cfg.rig.kind}: allowed: {', '.join(RIG_KINDS)}")
    if cfg.rig.agents not in ("arms", "cylinders"):
        raise ConfigError(f"rig.agents={cfg.rig.agents}: allowed: arms, cylinders")
    if not 2 <= int(cfg.rig.n_rams) <= MAX_RAMS or (cfg.rig.kind == "arms" and int(cfg.rig.n_rams) != 2):
        raise ConfigError(f"rig.n_rams={cfg.rig.n_rams}: must be an integer in [2, {MAX_RAMS}] (2 for rig.kind=arms)")
    for key in ("start_skew_s", "encoder_bias", "encoder_drift", "encoder_slip"):
        values = list(cfg.imperfections[key])
        if values and cfg.rig.kind == "arms":
            raise ConfigError(f"imperfections.{key}={values}: not modelled for rig.kind=arms; leave it empty")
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
            raise ConfigError(f"supply.pump_flow={supply.pump_flow}: one power unit needs one supply pressure for "
                              f"every cylinder (remove the per-cylinder supply_pressure overrides)")
        supply.validate(max(p.supply_pressure for p in cylinders))
    except ConfigError:
        raise
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if not math.isfinite(cfg.rig.first_node_x):
        raise ConfigError(f"rig.first_node_x={cfg.rig.first_node_x}: must be a finite number")
    strokes = [float(v) for v in cfg.rig.node_stroke]
    if cfg.rig.kind == "rams":
        if len(strokes) not in (1, n):
            raise ConfigError(f"rig.node_stroke={strokes}: give 1 or {n} strokes at rest [m]")
        for name, s, prm in zip(cylinder_names(cfg), strokes * n if len(strokes) == 1 else strokes, cylinders):
            if not (math.isfinite(s) and 0 <= s <= prm.stroke):
                raise ConfigError(f"rig.node_stroke={strokes}: {name} rests at {s:g} m, outside its stroke "
                                  f"[0, {parameter_key(cfg, name, 'stroke')}={prm.stroke:g}] m")
    for key in ("rig.base_distance", "rig.grasp_height"):
        _positive(cfg, key)
    rig = rig_description(cfg)
    from hydromj.simulator import check_batch

    try:  # a study batches its blocks, a run all its trials
        if "study" in cfg:
            check_batch(rig, int(cfg.study.block_trials), key="study.block_trials")
        else:
            check_batch(rig, int(cfg.trials))
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    at_rest = rig.at_rest()
    _check_stable_timestep(cfg, rig, at_rest, period)
    from hydromj.rig import spring_timestep_limit

    spring_limit, which = spring_timestep_limit(rig, at_rest)
    if cfg.sim.dt > 0.5 * spring_limit:  # half the bare limit: the servo loops add their own dynamics
        key = ("object.tension_stiffness" if "tension_bank" in which and cfg.object.tension_stiffness is not None
               else "object.stiffness")
        raise ConfigError(f"{key}={OmegaConf.select(cfg, key)}: the object's springs need sim.dt <= "
                          f"{0.5 * spring_limit:.3g} s ({which}); soften the object or shorten sim.dt")
    for cylinder in rig.cylinders:
        t_c = cylinder.parameters.control_period
        if t_c > 0 and (round(t_c / cfg.sim.dt) < 1 or abs(round(t_c / cfg.sim.dt) * cfg.sim.dt - t_c) > 1e-9 * t_c):
            raise ConfigError(f"hydraulics.control_period={t_c}: must be a whole number of physics steps "
                              f"sim.dt={cfg.sim.dt} (0: every step)")
    check_reference_in_stroke(cfg, rig)
    _check_trace_memory(cfg, rig)
    _validate_learning(cfg, period)


def _validate_timing(cfg: DictConfig) -> float:
    """The learning period, the physics step and the phases fit together; returns the period [s]."""
    period = learning_period(cfg)
    ratio = period / cfg.sim.dt
    if not (round(ratio) >= 1 and abs(ratio - round(ratio)) <= 1e-6 * ratio):
        raise ConfigError(f"sim.dt={cfg.sim.dt}: must divide the learning period 1/learn.rate_hz = {period:g} s "
                          f"(e.g. {period / max(1, math.ceil(period / 1e-3 - 1e-9)):g})")
    for key, least in (("baseline_s", 1), ("learn_s", 0), ("exploit_s", 0)):
        value = cfg.task[key] / period
        if (round(value) < least or abs(value - round(value)) > 1e-6 * max(1.0, value)
                or (round(value) == 0 and cfg.task[key] != 0)):
            whole = "a whole number (>= 1)" if least else "a whole number"
            raise ConfigError(f"task.{key}={cfg.task[key]}: must be {whole} of learning periods "
                              f"1/learn.rate_hz = {period:g} s")
    if round(ratio) > MAX_SUBSTEPS:
        raise ConfigError(f"sim.dt={cfg.sim.dt}: at most {MAX_SUBSTEPS} physics steps per learning period "
                          f"1/learn.rate_hz = {period:g} s, so sim.dt >= {period / MAX_SUBSTEPS:g} s")
    order = list(cfg.task.phase_order)
    if not (order[:1] == ["baseline"] and sorted(order) == sorted(PHASES)):
        raise ConfigError(f"task.phase_order={order}: allowed: baseline first, then learning and exploit in either "
                          f"order (e.g. [baseline, learning, exploit])")
    return period


def _check_stable_timestep(cfg: DictConfig, rig, at_rest, period: float) -> None:
    """sim.dt within every cylinder's stable limit; the error names the cylinder, its mode and the keys that set it."""
    from hydromj.hydraulics.cylinder import HydraulicCylinders
    from hydromj.hydraulics.parameters import MAX_HYDRAULIC_SUBSTEPS, MODE_FIELDS, STABILITY_LIMIT

    for cylinder in rig.cylinders:
        substeps = cylinder.parameters.hydraulic_substeps(float(cfg.sim.dt))
        if substeps > MAX_HYDRAULIC_SUBSTEPS:
            key = parameter_key(cfg, cylinder.actuator, "laminar_pressure")
            raise ConfigError(f"{key}={cylinder.parameters.laminar_pressure:g}: needs {substeps} chamber sub-steps per "
                              f"physics step of sim.dt={cfg.sim.dt} s, more than {MAX_HYDRAULIC_SUBSTEPS}; widen the "
                              f"laminar region (0: off)")
    model, data = at_rest
    masses = HydraulicCylinders(model, rig.cylinders, check_timestep=False).effective_mass(data)[0]
    worst = None
    for cylinder, mass in zip(rig.cylinders, masses):
        for mode, rate in cylinder.parameters.stiff_modes(float(mass)).items():
            if rate > 0 and (worst is None or STABILITY_LIMIT / rate < worst[0]):
                worst = (STABILITY_LIMIT / rate, cylinder, mode, float(mass))
    limit, cylinder, mode, mass = worst
    if cfg.sim.dt > limit:
        keys = _set_by(cfg, cylinder.actuator, MODE_FIELDS[mode], cylinder.parameters)
        mass_note = f" on its {mass:.3g} kg moving mass" if mode == "oil column" else ""
        steps = math.ceil(period / limit - 1e-9)
        raise ConfigError(f"sim.dt={cfg.sim.dt}: past the stability limit {limit:.3g} s of {cylinder.actuator}'s "
                          f"{mode}{mass_note} (set by {keys}); shorten sim.dt (e.g. {period / steps:g}) or change those")


def _check_trace_memory(cfg: DictConfig, rig) -> None:
    """The run keeps every physics step of trial 0 (its figure): refuse a protocol whose trace cannot fit."""
    import os

    from hydromj.runner import TraceRecorder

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
        key = max(phases, key=phases.get)
        longest = 0.25 * available / per_step * float(cfg.sim.dt)
        raise ConfigError(f"{key}={phases[key]:g}: the run keeps every physics step of trial 0 for its figure, about "
                          f"{need / 2**30:.3g} GiB of {available / 2**30:.1f} GiB available; at most {longest:.3g} s "
                          f"of protocol at sim.dt={cfg.sim.dt}")


def _validate_learning(cfg: DictConfig, period: float) -> None:
    from hydromj.agents.reward import REWARD_SHAPES
    from hydromj.agents.safety import SAFETY_RULES

    if cfg.learn.safety not in SAFETY_RULES:
        raise ConfigError(f"learn.safety={cfg.learn.safety}: allowed: {', '.join(SAFETY_RULES)}")
    if cfg.reward.shape not in REWARD_SHAPES:
        raise ConfigError(f"reward.shape={cfg.reward.shape}: allowed: {', '.join(REWARD_SHAPES)}")
    for key in ("learn.hidden_control", "learn.hidden_estimator"):
        if not 1 <= OmegaConf.select(cfg, key) <= MAX_HIDDEN:
            raise ConfigError(f"{key}={OmegaConf.select(cfg, key)}: must be an integer in [1, {MAX_HIDDEN}]")
    for key in ("learn.exploration_scale", "learn.correction_gain", "learn.input_scale", "reward.max_force", "learn.rollback_window_s",
                "learn.rollback_trigger", "comm.gamma", "comm.penalty_cap", "record.rate_hz"):
        _positive(cfg, key)
    for key in ("learn.output_rate", "learn.input_rate", "learn.estimator_rate", "learn.init_range"):
        value = OmegaConf.select(cfg, key)
        if not math.isfinite(value) or value < 0:
            raise ConfigError(f"{key}={value}: must be a number >= 0")
    if not 0.0 <= cfg.comm.drop_prob < 1.0:
        raise ConfigError(f"comm.drop_prob={cfg.comm.drop_prob}: must be in [0, 1)")
    from hydromj.agents.comm import TOPOLOGIES

    if cfg.comm.topology not in TOPOLOGIES:
        raise ConfigError(f"comm.topology={cfg.comm.topology}: allowed: {', '.join(TOPOLOGIES)}")
    if cfg.comm.period_s is not None:
        ratio = cfg.comm.period_s / period
        if not (math.isfinite(ratio) and round(ratio) >= 1 and abs(ratio - round(ratio)) <= 1e-6 * ratio):
            raise ConfigError(f"comm.period_s={cfg.comm.period_s}: must be a whole multiple (1, 2, ...) of the learning "
                              f"period 1/learn.rate_hz = {period:g} s, e.g. {period:g} or {2 * period:g}")
    message_period = period if cfg.comm.period_s is None else float(cfg.comm.period_s)
    if not (math.isfinite(cfg.comm.timeout_s) and cfg.comm.timeout_s > message_period):
        which = "1/learn.rate_hz" if cfg.comm.period_s is None else "comm.period_s"
        raise ConfigError(f"comm.timeout_s={cfg.comm.timeout_s}: must be a number > the message period "
                          f"{which} = {message_period:g} s")
    ratio = (1.0 / cfg.record.rate_hz) / cfg.sim.dt
    if abs(ratio - round(ratio)) > 1e-6 * ratio or round(ratio) < 1:
        raise ConfigError(f"record.rate_hz={cfg.record.rate_hz}: its period must be a multiple of sim.dt={cfg.sim.dt}")
    # Checked with render=false too: a bad value is reported where it is typed, not on a later run.
    if cfg.video.width % 2 or cfg.video.height % 2 or not 16 <= cfg.video.width <= 8192 or not 16 <= cfg.video.height <= 8192:
        raise ConfigError(f"video.width={cfg.video.width}, video.height={cfg.video.height}: even numbers in [16, 8192]")
    for key in ("video.fps", "video.playback_speed"):
        _positive(cfg, key)
    if cfg.record.trials < 0:
        raise ConfigError(f"record.trials={cfg.record.trials}: must be >= 0")
    from hydromj.agents import registry

    if cfg.agent not in registry.names():
        raise ConfigError(f"agent={cfg.agent}: allowed: {', '.join(registry.names())}")
    from hydromj import faults

    duration = float(cfg.task.baseline_s + (cfg.task.learn_s + cfg.task.exploit_s if cfg.learn.enabled else 0.0))
    try:
        faults.check(cfg, n_agents=n_rams(cfg), n_cylinders=len(cylinder_names(cfg)), duration_s=duration,
                     learning_agent=cfg.agent == "srv" and bool(cfg.learn.enabled),
                     null_margin_V=min(p.max_command - abs(p.null_bias) for p in ram_parameters(cfg)))
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if cfg.admittance.gain < 0 or not math.isfinite(cfg.admittance.gain):
        raise ConfigError(f"admittance.gain={cfg.admittance.gain}: must be a finite number >= 0 [m/N]")
    if cfg.admittance.time_constant_s < 0 or not math.isfinite(cfg.admittance.time_constant_s):
        raise ConfigError(f"admittance.time_constant_s={cfg.admittance.time_constant_s}: must be a finite number >= 0 [s]")
    if cfg.agent in ("ppo", "sac"):
        if cfg.init_from is None or not Path(str(cfg.init_from)).expanduser().is_file():
            raise ConfigError(f"init_from={cfg.init_from}: agent={cfg.agent} needs a saved policy file (.zip)")
    elif cfg.init_from is not None and cfg.agent != "srv":
        raise ConfigError(f"init_from={cfg.init_from}: agent={cfg.agent} has nothing to load (allowed with agent=srv, ppo, sac)")
    elif cfg.init_from is not None:
        from hydromj.checkpoint import check_compatible

        try:
            check_compatible(cfg.init_from, n_trials=int(cfg.trials), n_rams=n_rams(cfg),
                             hidden_control=int(cfg.learn.hidden_control),
                             hidden_estimator=int(cfg.learn.hidden_estimator))
        except (FileNotFoundError, ValueError) as exc:
            raise ConfigError(str(exc)) from None


def check_reference_in_stroke(cfg: DictConfig, rig) -> None:
    """Reject a plan that leaves any cylinder's stroke [0, L] (or an arm's reach)."""
    import numpy as np

    from hydromj.reference import check_task_arguments, get_profile

    profile = get_profile(cfg.task.profile)
    try:
        check_task_arguments(OmegaConf.to_container(cfg.task))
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
            who = f"ram {r + 1}" if rig.kind == "rams" else cylinder.actuator
            where = "task.offsets / rig.node_stroke" if rig.kind == "rams" else "task.centre / task.lift / task.tilt"
            raise ConfigError(
                f"task: {who} reference spans stroke [{lo:.3f}, {hi:.3f}] m, outside its stroke "
                f"{parameter_key(cfg, cylinder.actuator, 'stroke')}={cylinder.parameters.stroke:g} m "
                f"(check task.amplitude / {where})"
            )
