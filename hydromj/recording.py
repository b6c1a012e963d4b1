"""MCAP recording of a run's time series (JSON messages with JSON schemas).

Foxglove and the ``mcap`` reader open the file directly; every message has a
``t_s`` field and its log time is the simulated time. Topics, per recorded
trial ``b``:

* ``/trial<b>/object``: ram 1's load cell as measured [N] (for two rams the
  object force), the force in each of the object's springs [N] and the
  protocol phase;
* ``/trial<b>/ram<k>`` (``arm<k>`` on an arm rig): its own load cell as measured
  [N], position, reference, correction, tracking and actuator errors [m], and the
  learner's reward r, estimate r_hat, exploration sigma [mm], mean mu [mm] and
  communication penalty;
* ``/trial<b>/cylinder/<actuator>``: once per control period, stamped at its
  last sample (the start of its last physics step, the time its states belong
  to), the chamber pressures P1, P2 [Pa], the force A1 P1 - A2 P2 [N], the
  supply pressure [Pa] and ``stroke_m``, the stroke at the same instant.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from hydromj.records import PeriodRecord

_NUMBER = {"type": "number"}

OBJECT_SCHEMA = {
    "title": "hydromj.Object",
    "type": "object",
    "properties": {
        "t_s": _NUMBER,
        "force_N": _NUMBER,
        "spring_forces_N": {"type": "array", "items": _NUMBER},
        "phase": {"type": "string"},
    },
}

RAM_FIELDS = (
    "load_cell_N",
    "position_m",
    "reference_m",
    "correction_m",
    "tracking_error_m",
    "actuator_error_m",
    "reward",
    "reward_estimate",
    "sigma_mm",
    "mu_mm",
    "penalty",
)
RAM_SCHEMA = {
    "title": "hydromj.Ram",
    "type": "object",
    "properties": {"t_s": _NUMBER, **{name: _NUMBER for name in RAM_FIELDS}},
}

CYLINDER_FIELDS = ("stroke_m", "cap_pressure_Pa", "rod_pressure_Pa", "force_N", "supply_pressure_Pa")
CYLINDER_SCHEMA = {
    "title": "hydromj.Cylinder",
    "type": "object",
    "properties": {"t_s": _NUMBER, **{name: _NUMBER for name in CYLINDER_FIELDS}},
}

FAULT_SCHEMA = {
    "type": "object",
    "title": "hydromj.Fault",
    "description": "A scheduled fault starting or ending (hydromj.faults); its settings as further fields.",
    "properties": {
        "t_s": {"type": "number", "description": "time [s]"},
        "kind": {"type": "string"},
        "state": {"type": "string", "enum": ["start", "end"]},
        "ram": {"type": "integer", "description": "1-based ram (or cylinder) it hits"},
        "start_s": {"type": "number"},
        "end_s": {"type": "number"},
    },
}

# Learner signal name in LearningLoop.signals -> MCAP field.
_AGENT_FIELDS = {
    "reward": "reward",
    "r_hat": "reward_estimate",
    "sigma_mm": "sigma_mm",
    "mu_mm": "mu_mm",
    "penalty": "penalty",
}


class McapRecorder:
    """Observer writing the first ``n_trials`` trials every ``decimation`` physics steps.

    Args:
      path: file to write.
      n_trials: trials to record (the first ones).
      n_rams: N agents.
      decimation: physics steps per recorded sample.
      agent_names: channel names of the agents (default ``ram1`` ... ``ramN``).
      cylinders: ``(actuator name, piston area A1 [m^2], annulus area A2 [m^2])`` of
        each cylinder, for the per-period cylinder channels (none by default).
      faults: the run's scheduled faults (``hydromj.faults.schedule``): each start and end is a
        message on ``/trial<b>/events`` of every recorded trial it hits.
      timestep: the physics step [s]: a period's cylinder states are stamped at its last sample plus this.
    """

    def __init__(
        self,
        path: Path,
        *,
        n_trials: int,
        n_rams: int,
        decimation: int,
        agent_names: tuple[str, ...] | None = None,
        cylinders: tuple[tuple[str, float, float], ...] = (),
        faults: Sequence[Any] = (),
        timestep: float = 0.0,
    ) -> None:
        from mcap.writer import Writer  # start-up: mcap only when a run records

        self._file: BinaryIO = open(path, "wb")
        self._writer = Writer(self._file)
        self._writer.start(profile="", library="hydromj")
        object_schema = self._writer.register_schema("hydromj.Object", "jsonschema", json.dumps(OBJECT_SCHEMA).encode())
        ram_schema = self._writer.register_schema("hydromj.Ram", "jsonschema", json.dumps(RAM_SCHEMA).encode())
        self.trials = list(range(n_trials))
        self.n_rams = n_rams
        self.decimation = decimation
        self._object = {
            b: self._writer.register_channel(f"/trial{b}/object", "json", object_schema) for b in self.trials
        }
        names = agent_names or tuple(f"ram{r + 1}" for r in range(n_rams))
        self._rams = {
            (b, r): self._writer.register_channel(f"/trial{b}/{names[r]}", "json", ram_schema)
            for b in self.trials
            for r in range(n_rams)
        }
        self.cylinders = tuple(cylinders)
        if self.cylinders:
            cylinder_schema = self._writer.register_schema(
                "hydromj.Cylinder", "jsonschema", json.dumps(CYLINDER_SCHEMA).encode()
            )
            self._cylinders = {
                (b, c): self._writer.register_channel(f"/trial{b}/cylinder/{name}", "json", cylinder_schema)
                for b in self.trials
                for c, (name, _, _) in enumerate(self.cylinders)
            }
        self.timestep = float(timestep)
        self._step = 0
        self.messages = 0
        self._pending = sorted(
            [
                (t, state, f)
                for f in faults
                for t, state in ((f.start_s, "start"), (f.end_s, "end"))
                if any(f.hits(len(self.trials)))
            ],
            key=lambda item: item[0],
        )
        if self._pending:  # an events channel only where a recorded trial has a fault
            fault_schema = self._writer.register_schema(
                "hydromj.Fault", "jsonschema", json.dumps(FAULT_SCHEMA).encode()
            )
            self._events = {
                b: self._writer.register_channel(f"/trial{b}/events", "json", fault_schema) for b in self.trials
            }

    def _write_events(self, until_s: float) -> None:
        while self._pending and self._pending[0][0] < until_s:
            t, state, fault = self._pending.pop(0)
            stamp = int(round(t * 1e9))
            for b in np.flatnonzero(fault.hits(len(self.trials))):
                self._write(
                    self._events[int(b)],
                    stamp,
                    {"t_s": t, "state": state, **{k: v for k, v in fault.event().items() if k != "rigs"}},
                )

    def on_period(self, record: PeriodRecord) -> None:
        """Write the samples of this period that fall on the recording grid."""
        n = record.t.shape[0]
        if self._pending:
            step = float(record.t[-1] - record.t[0]) / (n - 1) if n > 1 else 0.0
            self._write_events(float(record.t[-1]) + 0.5 * step)
        picks = [i for i in range(n) if (self._step + i) % self.decimation == 0]
        self._step += n
        if self.cylinders and self.trials and record.pressures is not None:
            assert record.strokes is not None and record.supply_pressure is not None  # set with the pressures
            t = float(record.t[-1])  # the states are those of the period's last sample
            stamp = int(round(t * 1e9))
            for b in self.trials:
                for c, (_, a1, a2) in enumerate(self.cylinders):
                    p1, p2 = (float(v) for v in record.pressures[b, c])
                    self._write(
                        self._cylinders[(b, c)],
                        stamp,
                        {
                            "t_s": t,
                            "stroke_m": float(record.strokes[b, c]),
                            "cap_pressure_Pa": p1,
                            "rod_pressure_Pa": p2,
                            "force_N": a1 * p1 - a2 * p2,
                            "supply_pressure_Pa": float(record.supply_pressure[b]),
                        },
                    )
        if not picks or not self.trials:
            return
        agent = {field: record.agent.get(name) for name, field in _AGENT_FIELDS.items()}
        for i in picks:
            t = float(record.t[i])
            stamp = int(round(t * 1e9))
            for b in self.trials:
                self._write(
                    self._object[b],
                    stamp,
                    {
                        "t_s": t,
                        "force_N": float(record.force[i, b, 0]),
                        "spring_forces_N": record.springs[i, b].tolist(),
                        "phase": record.phase.name,
                    },
                )
                for r in range(self.n_rams):
                    pos = float(record.position[i, b, r])
                    ref = float(record.reference[i, r])
                    dx = float(record.correction[b, r])
                    msg: dict[str, float | None] = {
                        "t_s": t,
                        "load_cell_N": float(record.force[i, b, r]),
                        "position_m": pos,
                        "reference_m": ref,
                        "correction_m": dx,
                        "tracking_error_m": ref - pos,
                        "actuator_error_m": ref + dx - pos,
                    }
                    for field, values in agent.items():
                        msg[field] = None if values is None else float(values[b, r])
                    self._write(self._rams[(b, r)], stamp, msg)

    def _write(self, channel: int, stamp: int, message: dict) -> None:
        self._writer.add_message(channel, log_time=stamp, data=json.dumps(message).encode(), publish_time=stamp)
        self.messages += 1

    def close(self) -> None:
        """Finish the file (summary, index)."""
        self._writer.finish()
        self._file.close()


def read_topics(path: Path) -> dict[str, int]:
    """Message count per topic of an MCAP file (for checks and tests)."""
    from mcap.reader import make_reader  # start-up: mcap only when a run records

    counts: dict[str, int] = {}
    with open(path, "rb") as f:
        for _, channel, _ in make_reader(f).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts
