"""The fault kinds' settings (``faults.<kind>.*``): one dataclass a kind, :class:`FaultsConfig` holding them all,
and the kinds grouped by who injects them (:mod:`hydromj.faults`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Optional


# ----------------------------------------------------------------- configuration
@dataclass
class FaultEvent:
    """An instantaneous fault: at ``start_s`` [s], on ram ``ram`` (1-based) of trials ``rigs`` (null: all)."""

    enabled: bool = False
    """Schedule this fault in the run."""
    start_s: float = 25.0
    """When it strikes [s] (within the run)."""
    ram: int = 1
    """Which ram (1-based; for valve, encoder and end-stop faults on an arm rig, which of its cylinders)."""
    rigs: Optional[list[int]] = None
    """The trials it hits (global indices); null: every trial."""


@dataclass
class FaultWindow(FaultEvent):
    """A fault that lasts ``duration_s`` [s] from ``start_s``."""

    duration_s: float = 2.0
    """How long it lasts [s]."""


@dataclass
class CellStuck(FaultWindow):
    value_N: Optional[float] = None
    """The frozen reading [N]; null: the last reading before the fault."""


@dataclass
class CellSpikes(FaultWindow):
    amplitude_N: float = 150.0
    """Height of each spike [N], random sign."""
    rate_hz: float = 10.0
    """Mean number of spikes per second (Bernoulli per physics sample)."""


@dataclass
class CellNoiseBurst(FaultWindow):
    std_N: float = 5.0
    """Standard deviation of the added white noise [N] per physics sample."""


@dataclass
class CellDrift(FaultWindow):
    duration_s: float = 10.0
    rate_N_per_s: float = 2.0
    """Growth of the offset [N/s] (the cell is re-zeroed when the window ends)."""


@dataclass
class EncoderGlitch(FaultWindow):
    duration_s: float = 0.5
    value_m: float = 0.005
    """Error of the reading during the glitch [m], in the ram's own stroke frame."""


@dataclass
class EncoderCountLoss(FaultWindow):
    duration_s: float = 1.0
    value_m: float = 0.002
    """Counts lost, accumulated evenly over the window and kept after it [m]."""


@dataclass
class CommDelay(FaultWindow):
    delay_s: float = 0.02
    """Fixed delay of every message [s]."""
    jitter_s: float = 0.01
    """Extra delay, uniform in [0, jitter_s] per message [s]."""


@dataclass
class CommReorder(FaultWindow):
    spread_s: float = 0.05
    """Each message is held uniformly 0 to spread_s [s], so later ones can overtake it."""


@dataclass
class CommSilent(FaultWindow):
    duration_s: float = 5.0


@dataclass
class ValveStuck(FaultWindow):
    duration_s: float = 0.2


@dataclass
class ValveBlockage(FaultWindow):
    duration_s: float = 5.0
    flow_fraction: float = 0.5
    """The valve's flow gain as a fraction of its own (0 < f <= 1)."""


@dataclass
class ValveNullShift(FaultWindow):
    duration_s: float = 5.0
    command_V: float = 0.2
    """Null shift as a command offset on the spool [V]."""


@dataclass
class SupplyDip(FaultWindow):
    pressure_fraction: float = 0.6
    """Supply pressure (pump setting) as a fraction of its own (0 < f <= 1); the rig's every cylinder."""


@dataclass
class EndStop(FaultWindow):
    duration_s: float = 0.5
    end: str = "extend"
    """extend: the servo is driven 10 mm past the full stroke | retract: 10 mm below 0."""


@dataclass
class FaultsConfig:
    """Scheduled faults (``hydromj.faults``); every kind is off until ``faults.<kind>.enabled=true``."""

    cell_dropout: FaultWindow = field(default_factory=FaultWindow)
    cell_stuck: CellStuck = field(default_factory=CellStuck)
    cell_spikes: CellSpikes = field(default_factory=CellSpikes)
    cell_noise_burst: CellNoiseBurst = field(default_factory=CellNoiseBurst)
    cell_drift: CellDrift = field(default_factory=CellDrift)
    encoder_glitch: EncoderGlitch = field(default_factory=EncoderGlitch)
    encoder_count_loss: EncoderCountLoss = field(default_factory=EncoderCountLoss)
    comm_loss: FaultWindow = field(default_factory=FaultWindow)
    comm_delay: CommDelay = field(default_factory=CommDelay)
    comm_reorder: CommReorder = field(default_factory=CommReorder)
    comm_silent: CommSilent = field(default_factory=CommSilent)
    valve_stuck: ValveStuck = field(default_factory=ValveStuck)
    valve_blockage: ValveBlockage = field(default_factory=ValveBlockage)
    valve_null_shift: ValveNullShift = field(default_factory=ValveNullShift)
    supply_dip: SupplyDip = field(default_factory=SupplyDip)
    end_stop: EndStop = field(default_factory=EndStop)
    weights_nonfinite: FaultEvent = field(default_factory=FaultEvent)


FAULT_KINDS = tuple(f.name for f in dataclasses.fields(FaultsConfig))
CELL_KINDS = ("cell_dropout", "cell_stuck", "cell_spikes", "cell_noise_burst", "cell_drift")
ENCODER_KINDS = ("encoder_glitch", "encoder_count_loss")
COMM_KINDS = ("comm_loss", "comm_delay", "comm_reorder", "comm_silent")
VALVE_KINDS = ("valve_stuck", "valve_blockage", "valve_null_shift", "supply_dip", "end_stop")
CYLINDER_KINDS = ENCODER_KINDS + VALVE_KINDS
"""Kinds whose ``ram`` indexes the rig's cylinders (the arms' six) rather than its agents."""
END_STOP_MARGIN_M = 0.01
"""How far past the stroke end an ``end_stop`` fault drives the servo reference [m]."""
