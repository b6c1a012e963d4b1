"""The schema: every key a user can set, typed and documented (Hydra structured configs).

Each section is a dataclass; where a section configures a typed object of a
lower layer (a cylinder's :class:`~hydromj.hydraulics.parameters.CylinderParameters`,
the power unit, the SRV and admittance settings, the faults) it mirrors that
object's fields, so the object stays the one source of truth and owns its
checks. Each field's docstring is its meaning (``--help`` prints it).
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field
from typing import Any, Dict, Optional

from hydromj.agents.settings import MAX_HIDDEN as MAX_HIDDEN  # re-exported
from hydromj.agents.settings import AdmittanceSettings, SRVSettings
from hydromj.faults import FaultsConfig
from hydromj.hydraulics.parameters import CylinderParameters, SupplyParameters

MAX_RAMS = 16
"""Most rams a rig may have (a chain of 15 springs)."""
MAX_SUBSTEPS = 10_000
"""Most physics steps per control period (sim.dt >= 1 us at the paper's 100 Hz)."""


@dataclass
class TaskConfig:
    """Reference profile and protocol phases (a YAML file in ``tasks/``)."""

    name: str = "sine"
    """The task's name (its file in ``tasks/``; used in the default outdir and the figures)."""
    profile: str = "sine"
    """The reference profile (``hydromj.reference.PROFILES``): sine | chirp | stopstart | carry | carry_stopstart."""
    amplitude: float = 0.2
    """Sine amplitude [m] (Eqs. 11-12: 200 mm)."""
    frequency_hz: float = 0.25
    """Sine frequency [Hz] (0.5 pi rad/s)."""
    sweep_start_hz: float = 0.2
    """chirp: the sweep's frequency at t = 0 [Hz]."""
    sweep_end_hz: float = 8.0
    """chirp: its frequency at the end of the baseline [Hz] (held after it)."""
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
    """The rig's name (its file in ``rigs/``; shown in the figures)."""
    kind: str = "rams"
    """rams: N rams on a chain of springs (``hydromj.rig``) | arms: two hydraulic arms carrying a bar
    (``hydromj.arms``)."""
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
        (f.name, type(f.default), field(default=f.default)) for f in dataclasses.fields(source) if f.name not in exclude
    ]


SupplyConfig = dataclasses.make_dataclass("SupplyConfig", _mirror(SupplyParameters))
SupplyConfig.__doc__ = (
    "Each rig's power unit, shared by its cylinders (see hydromj.hydraulics.supply); "
    "default pump_flow=inf: the paper's ideal supply at hydraulics.supply_pressure."
)

# The loop gain of CylinderParameters is control.kp.
HydraulicsConfig = dataclasses.make_dataclass(
    "HydraulicsConfig", _mirror(CylinderParameters, exclude=("proportional_gain",))
)
HydraulicsConfig.__doc__ = "Valve and cylinder parameters [SI]; defaults: paper Table 1 (see CylinderParameters)."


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


# A section built by make_dataclass is a run-time value a type checker cannot follow: to it the
# name is Any (a field annotated with it is still typed for OmegaConf, which reads it at run time).
if typing.TYPE_CHECKING:
    LearnConfig: typing.TypeAlias = Any
    AdmittanceConfig: typing.TypeAlias = Any
else:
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
    """``comm=true``: the rams exchange their position errors (Eqs. 14-17)."""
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


if not typing.TYPE_CHECKING:
    AdmittanceConfig = dataclasses.make_dataclass("AdmittanceConfig", _mirror(AdmittanceSettings))
AdmittanceConfig.__doc__ = AdmittanceSettings.__doc__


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
    """Frame width [pixels] (even)."""
    height: int = 480
    """Frame height [pixels] (even)."""
    playback_speed: float = 1.0
    """Video time per simulated time."""
    camera: str = "front"
    """The model's camera to film from."""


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
    srv (the paper's learners) | p_only | admittance | oracle | ppo | sac (a trained central policy:
    init_from=PATH.zip) | ippo (trained per-ram policies: init_from=PATH.pt)."""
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
    """The study's name (its file in ``studies/``; names the default outdir and the figures)."""
    metric_phase: str = "exploit"
    """Phase whose per-trial metrics the figure shows (exploit | learning | baseline)."""
    figure: str = "scatter"
    """scatter: per-trial rms F and c1 (Figs. 6, 8) | sweep: rms reduction vs the swept value |
    table: one row per condition (``table.md`` and a bar chart of rms force, peaks, runaways, interventions)."""
    sweep_keys: list[str] = field(default_factory=list)
    """Config keys set together to each of ``sweep_values`` (one condition each)."""
    sweep_values: list[Any] = field(default_factory=list)
    """The values of a sweep, one condition each."""
    sweep_label: str = ""
    """Axis label of the swept value."""
    conditions: Dict[str, Any] = field(default_factory=dict)
    """Named conditions instead of a sweep: ``label -> {config key: value, ...}`` (e.g. one per fault)."""
    block_trials: int = 250
    """Trials run together as one batch: the unit of work, of resume and of chunks.
    Larger blocks spread the learners' and the run loop's per-instant overhead over more trials
    (what learning adds per trial-step falls from ~0.6x the bare-MuJoCo floor at 125 to ~0.4x at
    250, benchmarks/bench_learning.py); 250 gives a 500-trial study 2 blocks, one per core, and an
    interruption costs at most one block per core (~20 s for fig6 here)."""
    workers: int = 2
    """Processes sharing the blocks on this machine."""
    chunk: Optional[int] = None
    """Compute only the blocks whose index % n_chunks == chunk (one job of a multirun)."""
    n_chunks: int = 1
    """How many jobs share the blocks (with ``study.chunk``)."""
    traces: list[int] = field(default_factory=list)
    """Global trial indices (of the first condition) whose full time series are kept and plotted."""


@dataclass
class StudyConfig(TrainConfig):
    """``python -m hydromj.study`` configuration: a run config plus the study."""

    defaults: list[Any] = field(
        default_factory=lambda: ["_self_", {"rig": "simulation"}, {"task": "sine"}, {"study": "fig6"}]
    )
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

    return walk(APPS[config_name], "")


APPS: dict[str, type] = {"train": TrainConfig, "study_app": StudyConfig, "deploy_app": DeployConfig}
"""Each app's schema by its config name."""
