"""MCAP recording of a run's time series (JSON messages with JSON schemas).

Foxglove and the ``mcap`` reader open the file directly; every message has a
``t_s`` field and its log time is the simulated time. Topics, per recorded
trial ``b``:

* ``/trial<b>/object``: ram 1's load cell as measured [N] (for two rams the
  object force), the force in each of the object's springs [N] and the
  protocol phase;
* ``/trial<b>/ram<k>``: its own load cell as measured [N], position, reference,
  correction, tracking and actuator errors [m], and the learner's reward r,
  estimate r_hat, exploration sigma [mm], mean mu [mm] and communication
  penalty.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import BinaryIO

from hydromj.runner import PeriodRecord

_NUMBER = {"type": "number"}

OBJECT_SCHEMA = {
    "title": "hydromj.Object",
    "type": "object",
    "properties": {"t_s": _NUMBER, "force_N": _NUMBER, "spring_forces_N": {"type": "array", "items": _NUMBER},
                   "phase": {"type": "string"}},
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

# Learner signal name in LearningLoop.signals -> MCAP field.
_AGENT_FIELDS = {"reward": "reward", "r_hat": "reward_estimate", "sigma_mm": "sigma_mm", "mu_mm": "mu_mm", "penalty": "penalty"}


class McapRecorder:
    """Observer writing the first ``n_trials`` trials every ``decimation`` physics steps.

    Args:
      path: file to write.
      n_trials: trials to record (the first ones).
      n_rams: N.
      decimation: physics steps per recorded sample.
    """

    def __init__(self, path: Path, *, n_trials: int, n_rams: int, decimation: int) -> None:
        from mcap.writer import Writer

        self._file: BinaryIO = open(path, "wb")
        self._writer = Writer(self._file)
        self._writer.start(profile="", library="hydromj")
        object_schema = self._writer.register_schema("hydromj.Object", "jsonschema", json.dumps(OBJECT_SCHEMA).encode())
        ram_schema = self._writer.register_schema("hydromj.Ram", "jsonschema", json.dumps(RAM_SCHEMA).encode())
        self.trials = list(range(n_trials))
        self.n_rams = n_rams
        self.decimation = decimation
        self._object = {b: self._writer.register_channel(f"/trial{b}/object", "json", object_schema) for b in self.trials}
        self._rams = {
            (b, r): self._writer.register_channel(f"/trial{b}/ram{r + 1}", "json", ram_schema)
            for b in self.trials
            for r in range(n_rams)
        }
        self._step = 0
        self.messages = 0

    def on_period(self, record: PeriodRecord) -> None:
        """Write the samples of this period that fall on the recording grid."""
        n = record.t.shape[0]
        picks = [i for i in range(n) if (self._step + i) % self.decimation == 0]
        self._step += n
        if not picks or not self.trials:
            return
        agent = {field: record.agent.get(name) for name, field in _AGENT_FIELDS.items()}
        for i in picks:
            t = float(record.t[i])
            stamp = int(round(t * 1e9))
            for b in self.trials:
                self._write(self._object[b], stamp, {"t_s": t, "force_N": float(record.force[i, b, 0]),
                                                     "spring_forces_N": record.springs[i, b].tolist(),
                                                     "phase": record.phase.name})
                for r in range(self.n_rams):
                    pos = float(record.position[i, b, r])
                    ref = float(record.reference[i, r])
                    dx = float(record.correction[b, r])
                    msg = {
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
    from mcap.reader import make_reader

    counts: dict[str, int] = {}
    with open(path, "rb") as f:
        for _, channel, _ in make_reader(f).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts

