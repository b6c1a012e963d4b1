"""What a rig logged: hydromj's own ``recording.mcap``, or a CSV from anywhere else.

The CSV layout (one header row, SI units, comma-separated, one row per sample):

========================================  ========================================================
column                                    meaning
========================================  ========================================================
``t_s``                                   time [s], increasing (the first row is the start, at rest)
``ram<k>_reference_m``                    ram k's reference along the rig's x [m] (its P loop's input)
``ram<k>_correction_m`` (optional)        a correction added to it [m], held per control period (0 if absent)
``ram<k>_position_m``                     ram k's rod-end position along x [m] (its encoder)
``ram<k>_load_cell_N``                    ram k's load cell as its computer reads it [N]
``<actuator>_cap_pressure_Pa`` (optional) a cylinder's cap-side chamber pressure [Pa]
``<actuator>_rod_pressure_Pa`` (optional) its rod-side chamber pressure [Pa]
========================================  ========================================================

``k`` runs 1..N over the rig's rams, ``<actuator>`` over its cylinders
(``ram1_cylinder`` ...). The two kinds of sample may have their own times: a row
with only ``t_s`` and the pressures (or only the ram columns) is fine, the other
cells left empty. A log of the valve commands instead of the
references cannot be replayed (the P loop closes inside the physics step).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hydromj.errors import ConfigError

SIGNALS = ("position", "load_cell", "pressure")
"""What a fit compares: rod-end positions [m], load cells [N], chamber pressures [Pa]."""


@dataclasses.dataclass(frozen=True)
class Recording:
    """A rig's inputs and outputs over time.

    Attributes:
      t: ``(n,)`` sample times [s] from 0 (the rig at rest at the first sample).
      reference: ``(n, N)`` each ram's reference [m].
      correction: ``(n, N)`` a correction held on it [m] (zeros without learning).
      position: ``(n, N)`` each ram's rod-end position [m].
      load_cell: ``(n, N)`` each ram's load cell as read [N].
      pressure_t: ``(m,)`` times of the pressure samples [s] (empty: none).
      pressure: ``(m, C, 2)`` cap- and rod-side pressure of each cylinder [Pa].
      source: where it came from (a path).
    """

    t: np.ndarray
    reference: np.ndarray
    correction: np.ndarray
    position: np.ndarray
    load_cell: np.ndarray
    pressure_t: np.ndarray
    pressure: np.ndarray
    source: str = ""

    @property
    def n_rams(self) -> int:
        """N."""
        return self.reference.shape[1]

    @property
    def duration_s(self) -> float:
        """Time of the last sample [s]."""
        return float(self.t[-1])

    @property
    def has_pressures(self) -> bool:
        """Whether chamber pressures were logged."""
        return self.pressure_t.size > 0

    def signal(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """``(times (m,), values (m, channels))`` of ``position``, ``load_cell`` or ``pressure``."""
        if name == "pressure":
            return self.pressure_t, self.pressure.reshape(self.pressure.shape[0], -1)
        return self.t, getattr(self, name)

    def with_noise(
        self, *, position_m: float, load_cell_N: float, pressure_Pa: float, position_resolution_m: float, seed: int
    ) -> Recording:
        """This recording as sensors would log it: white noise of these standard deviations, positions quantised."""
        rng = np.random.default_rng(seed)
        position = self.position + position_m * rng.standard_normal(self.position.shape)
        if position_resolution_m > 0:
            position = np.floor(position / position_resolution_m + 0.5) * position_resolution_m
        return dataclasses.replace(
            self,
            position=position,
            load_cell=self.load_cell + load_cell_N * rng.standard_normal(self.load_cell.shape),
            pressure=self.pressure + pressure_Pa * rng.standard_normal(self.pressure.shape),
        )


def load(path: str | Path, *, n_rams: int, cylinders: Sequence[str], trial: int = 0) -> Recording:
    """Read a ``.mcap`` (hydromj's, trial ``trial``) or a ``.csv`` (the layout above) of a rig of ``n_rams`` rams.

    Raises:
      ConfigError: naming ``recording`` when the file is missing, unreadable or does not fit the rig.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"recording={path}: no such file")
    if p.suffix == ".mcap":
        rec = _load_mcap(p, n_rams=n_rams, cylinders=cylinders, trial=trial)
    elif p.suffix == ".csv":
        rec = _load_csv(p, n_rams=n_rams, cylinders=cylinders)
    else:
        raise ConfigError(f"recording={path}: allowed: a .mcap (hydromj's recording) or a .csv")
    _check(rec, str(path))
    return rec


def _check(rec: Recording, where: str) -> None:
    if rec.t.size < 10:
        raise ConfigError(f"recording={where}: {rec.t.size} samples; need at least 10")
    if not np.all(np.diff(rec.t) > 0):
        raise ConfigError(f"recording={where}: times must increase")
    for name in ("reference", "correction", "position", "load_cell"):
        if not np.isfinite(getattr(rec, name)).all():
            raise ConfigError(f"recording={where}: {name} has non-finite samples")
    if rec.pressure.size and not np.isfinite(rec.pressure).all():
        raise ConfigError(f"recording={where}: pressure has non-finite samples")


def _load_mcap(path: Path, *, n_rams: int, cylinders: Sequence[str], trial: int) -> Recording:
    from mcap.reader import make_reader  # start-up: mcap only when a recording is read

    rams: dict[int, list[dict]] = {k: [] for k in range(n_rams)}
    pressures: dict[int, list[dict]] = {c: [] for c in range(len(cylinders))}
    topics_seen: set[str] = set()
    ram_topics = {f"/trial{trial}/ram{k + 1}": k for k in range(n_rams)}
    cyl_topics = {f"/trial{trial}/cylinder/{name}": c for c, name in enumerate(cylinders)}
    try:
        with open(path, "rb") as f:
            for _, channel, message in make_reader(f).iter_messages():
                topics_seen.add(channel.topic)
                if channel.topic in ram_topics:
                    rams[ram_topics[channel.topic]].append(json.loads(message.data))
                elif channel.topic in cyl_topics:
                    pressures[cyl_topics[channel.topic]].append(json.loads(message.data))
    except Exception as exc:  # the reader raises many kinds on a damaged file
        raise ConfigError(f"recording={path}: not a readable MCAP file ({type(exc).__name__})") from None
    missing = [t for t, k in ram_topics.items() if not rams[k]]
    if missing:
        trials = sorted({t.split("/")[1] for t in topics_seen if t.startswith("/trial")})
        raise ConfigError(
            f"recording={path}: no {missing[0]} (identify.trial={trial}, rig of {n_rams} rams); it holds "
            f"{', '.join(trials) or 'no trials'}"
        )

    def column(rows: list[dict], field: str) -> np.ndarray:
        return np.array([math.nan if r.get(field) is None else r[field] for r in rows], dtype=np.float64)

    t = column(rams[0], "t_s")
    for k in range(1, n_rams):
        if len(rams[k]) != t.size or not np.allclose(column(rams[k], "t_s"), t):
            raise ConfigError(f"recording={path}: ram{k + 1}'s samples are not at ram1's times")
    stack = lambda field: np.stack([column(rams[k], field) for k in range(n_rams)], axis=1)  # noqa: E731
    pressure_t, pressure = np.zeros(0), np.zeros((0, len(cylinders), 2))
    if all(pressures.values()):
        pressure_t = column(pressures[0], "t_s")
        pressure = np.stack(
            [
                np.stack([column(pressures[c], "cap_pressure_Pa"), column(pressures[c], "rod_pressure_Pa")], axis=1)
                for c in range(len(cylinders))
            ],
            axis=1,
        )
    return Recording(
        t=t,
        reference=stack("reference_m"),
        correction=stack("correction_m"),
        position=stack("position_m"),
        load_cell=stack("load_cell_N"),
        pressure_t=pressure_t,
        pressure=pressure,
        source=str(path),
    )


def csv_columns(n_rams: int, cylinders: Sequence[str]) -> tuple[list[str], list[str]]:
    """``(required, optional)`` column names of a CSV recording of this rig."""
    required = ["t_s"]
    optional = []
    for k in range(1, n_rams + 1):
        required += [f"ram{k}_reference_m", f"ram{k}_position_m", f"ram{k}_load_cell_N"]
        optional.append(f"ram{k}_correction_m")
    for name in cylinders:
        optional += [f"{name}_cap_pressure_Pa", f"{name}_rod_pressure_Pa"]
    return required, optional


def _load_csv(path: Path, *, n_rams: int, cylinders: Sequence[str]) -> Recording:
    required, _ = csv_columns(n_rams, cylinders)
    with open(path, newline="") as f:
        reader = csv.reader(f)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise ConfigError(f"recording={path}: empty file") from None
        rows = list(reader)
    missing = [c for c in required if c not in header]
    if missing:
        raise ConfigError(f"recording={path}: no column {missing[0]}; a CSV needs {', '.join(required)}")
    try:
        table = np.array([[float(v) if v.strip() else math.nan for v in row] for row in rows if row], dtype=np.float64)
    except ValueError as exc:
        raise ConfigError(f"recording={path}: {exc}") from None
    if table.ndim != 2 or table.shape[1] != len(header):
        raise ConfigError(f"recording={path}: every row needs {len(header)} fields")
    col = {name: table[:, i] for i, name in enumerate(header)}
    ram_rows = np.isfinite(np.stack([col[c] for c in required], axis=1)).all(axis=1)
    zeros = np.zeros(table.shape[0])

    def ram(field: str) -> np.ndarray:
        return np.stack([col.get(f"ram{k}_{field}", zeros)[ram_rows] for k in range(1, n_rams + 1)], axis=1)

    names = [f"{c}_{side}_pressure_Pa" for c in cylinders for side in ("cap", "rod")]
    pressure_t, pressure = np.zeros(0), np.zeros((0, len(cylinders), 2))
    if all(n in col for n in names):
        values = np.stack([col[n] for n in names], axis=1)
        rows_with = np.isfinite(values).all(axis=1)
        pressure_t = col["t_s"][rows_with]
        pressure = values[rows_with].reshape(-1, len(cylinders), 2)
    elif any(n in col for n in names):
        absent = next(n for n in names if n not in col)
        raise ConfigError(f"recording={path}: pressures of some cylinders but no column {absent}")
    return Recording(
        t=col["t_s"][ram_rows],
        reference=ram("reference_m"),
        correction=ram("correction_m"),
        position=ram("position_m"),
        load_cell=ram("load_cell_N"),
        pressure_t=pressure_t,
        pressure=pressure,
        source=str(path),
    )


def write_csv(rec: Recording, path: str | Path, cylinders: Sequence[str]) -> None:
    """Write ``rec`` in the CSV layout above: one row per time of either kind of sample, the other cells empty."""
    header = ["t_s"]
    for k in range(1, rec.n_rams + 1):
        header += [f"ram{k}_{f}" for f in ("reference_m", "correction_m", "position_m", "load_cell_N")]
    if rec.has_pressures:
        header += [f"{c}_{side}_pressure_Pa" for c in cylinders for side in ("cap", "rod")]
    times = np.union1d(rec.t, rec.pressure_t)
    table = np.full((times.size, len(header)), np.nan)
    table[:, 0] = times
    rows = np.searchsorted(times, rec.t)
    for k in range(rec.n_rams):
        for j, field in enumerate(("reference", "correction", "position", "load_cell")):
            table[rows, 1 + 4 * k + j] = getattr(rec, field)[:, k]
    if rec.has_pressures:
        table[np.searchsorted(times, rec.pressure_t), 1 + 4 * rec.n_rams :] = rec.pressure.reshape(
            rec.pressure_t.size, -1
        )
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        for row in table:
            writer.writerow(["" if math.isnan(v) else repr(float(v)) for v in row])
