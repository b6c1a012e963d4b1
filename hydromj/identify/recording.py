"""What a rig logged: hydromj's own ``recording.mcap``, or a CSV from anywhere else.

The CSV layout (one header row, SI units, comma-separated, one row per sample):

========================================  ========================================================
column                                    meaning
========================================  ========================================================
``t_s``                                   time [s] from 0, increasing (the first row is the start, at rest)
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

A recording is checked like any input: each problem is refused in one line
naming the file's line (1-based, the header is line 1), the column and what is
allowed (:class:`~hydromj.errors.ConfigError`). Refused: a ragged row, a cell
that is not a number, a row with some ram columns empty and others not, a
non-finite cell (``identify.drop_nonfinite_rows=true`` drops such rows, and rows
that hold no sample, with a note), times that do not increase, a first time
other than 0 (``identify.shift_time_origin=true`` takes the first row as 0:
absolute time stamps), samples more than :data:`MAX_INTERVAL_S` apart
(milliseconds?), a reference whose motion is too fast for its sample rate
(:func:`reference_bandwidth`: the replay interpolates it), and, once the run
config is known (:func:`check_replay`), a start not at rest at the reference and
pressures logged off control periods' last samples.
"""

from __future__ import annotations

import array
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
MIN_SAMPLES = 10
"""Fewest ram samples a recording needs."""
MAX_INTERVAL_S = 0.05
"""Largest median interval between ram samples [s] (20 Hz): longer ones are time stamps in ms or us."""
ORIGIN_TOLERANCE_S = 1e-9
"""The first ram sample's time must be 0 within this [s] (or ``identify.shift_time_origin=true``)."""
BANDWIDTH_POWER = 0.99
"""A reference's bandwidth: the frequency below which this fraction of its velocity's power lies."""
TAPER = 0.05
"""The fraction of a reference tapered at each end before its spectrum (a Tukey window)."""
RATE_FACTOR = 10.0
"""The ram samples' rate must be at least this times the references' bandwidth: the replay interpolates the
references with a cubic spline, off by ~A (2 pi f / rate)^4 / 384 (8 um for 8 mm at a tenth of the rate)."""
REST_SIGMAS = 5.0
"""At the first sample each position must be within this many ``identify.sigma_position_m`` of its reference
(the replay starts at rest there), and move no more than the reference over the first interval plus that."""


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
      lines: ``(n,)`` the file line (1-based) of each ram sample of a CSV (empty: not from a CSV).
      pressure_lines: ``(m,)`` the same for the pressure samples.
      notes: what was accepted on an explicit key (rows dropped, times shifted).
      key: the config key that named the file (``recording`` or ``identify.validation``), for messages.
    """

    t: np.ndarray
    reference: np.ndarray
    correction: np.ndarray
    position: np.ndarray
    load_cell: np.ndarray
    pressure_t: np.ndarray
    pressure: np.ndarray
    source: str = ""
    lines: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    pressure_lines: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    notes: tuple[str, ...] = ()
    key: str = "recording"

    def where(self, i: int, pressure: bool = False) -> str:
        """Where sample ``i`` (of the rams, or of the pressures) is in the file: ``line L`` or ``sample i + 1``."""
        lines = self.pressure_lines if pressure else self.lines
        return f"line {int(lines[i])}" if lines.size else f"{'pressure ' if pressure else ''}sample {i + 1}"

    def refuse(self, text: str) -> ConfigError:
        """A :class:`ConfigError` naming this recording's key and path."""
        return ConfigError(f"{self.key}={self.source}: {text}")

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
            return self.pressure_t, self.pressure.reshape(self.pressure.shape[0], 2 * self.pressure.shape[1])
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


def load(
    path: str | Path,
    *,
    n_rams: int,
    cylinders: Sequence[str],
    trial: int = 0,
    key: str = "recording",
    drop_nonfinite_rows: bool = False,
    shift_time_origin: bool = False,
) -> Recording:
    """Read a ``.mcap`` (hydromj's, trial ``trial``) or a ``.csv`` (the layout above) of a rig of ``n_rams`` rams.

    Args:
      key: the config key that named ``path`` (in messages).
      drop_nonfinite_rows: drop a CSV's rows with a non-finite cell or no sample (``identify.drop_nonfinite_rows``)
        instead of refusing them.
      shift_time_origin: take the first ram sample's time as 0 (``identify.shift_time_origin``) instead of
        refusing a recording that does not start at 0.

    Raises:
      ConfigError: one line naming ``key`` (and the line, column or key) when the file is missing, unreadable or
        does not fit the rig (module docstring).
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{key}={path}: no such file")
    if p.suffix == ".mcap":
        rec = _load_mcap(p, n_rams=n_rams, cylinders=cylinders, trial=trial)
    elif p.suffix == ".csv":
        rec = _load_csv(p, n_rams=n_rams, cylinders=cylinders, key=key, drop_nonfinite_rows=drop_nonfinite_rows)
    else:
        raise ConfigError(f"{key}={path}: allowed: a .mcap (hydromj's recording) or a .csv")
    return _check(dataclasses.replace(rec, key=key, source=str(path)), shift_time_origin)


def _check(rec: Recording, shift_time_origin: bool) -> Recording:
    """The checks of any recording (module docstring); returns it, its times shifted where asked."""
    if rec.t.size < MIN_SAMPLES:
        raise rec.refuse(f"{rec.t.size} ram samples; need at least {MIN_SAMPLES}")
    for name in ("reference", "correction", "position", "load_cell", "pressure"):
        values = getattr(rec, name)
        bad = (
            np.flatnonzero(~np.isfinite(values.reshape(values.shape[0], -1)).all(axis=1))
            if values.size
            else np.zeros(0, dtype=np.int64)
        )
        if bad.size:
            raise rec.refuse(f"{rec.where(int(bad[0]), name == 'pressure')}: {name} is not finite")
    for times, pressure in ((rec.t, False), (rec.pressure_t, True)):
        back = np.flatnonzero(np.diff(times) <= 0)
        if back.size:
            i = int(back[0]) + 1
            raise rec.refuse(
                f"{rec.where(i, pressure)}: t_s={times[i]!r} is not after {times[i - 1]!r} "
                f"({rec.where(i - 1, pressure)}); times must increase"
            )
    origin = float(rec.t[0])
    if abs(origin) > ORIGIN_TOLERANCE_S:
        if not shift_time_origin:
            raise rec.refuse(
                f"{rec.where(0)}: t_s={origin!r} at the first sample; allowed: 0 (the start, at rest); absolute "
                "time stamps? identify.shift_time_origin=true takes the first sample as t = 0"
            )
        rec = dataclasses.replace(
            rec,
            t=rec.t - origin,
            pressure_t=rec.pressure_t - origin,
            notes=(*rec.notes, f"times shifted by {-origin:+.10g} s: the first sample is t = 0"),
        )
    if rec.pressure_t.size and rec.pressure_t[0] < -ORIGIN_TOLERANCE_S:
        raise rec.refuse(f"{rec.where(0, True)}: a pressure sample at t={rec.pressure_t[0]:.6g} s, before the start")
    interval = float(np.median(np.diff(rec.t)))
    if interval > MAX_INTERVAL_S * (1 + 1e-9):
        raise rec.refuse(
            f"t_s: samples {interval:.4g} s apart (median) over {rec.duration_s:.6g} s; allowed: at most "
            f"{MAX_INTERVAL_S:g} s apart (t_s is in seconds: milliseconds or microseconds?)"
        )
    bandwidth = reference_bandwidth(rec.t, rec.reference)
    rate = 1.0 / interval
    k = int(np.argmax(bandwidth))
    if rate < RATE_FACTOR * bandwidth[k]:
        raise rec.refuse(
            f"ram{k + 1}_reference_m: {100 * BANDWIDTH_POWER:g} % of its velocity's power lies below "
            f"{bandwidth[k]:.3g} Hz, but it was sampled at {rate:.4g} Hz; allowed: at least {RATE_FACTOR:g} x that "
            f"({RATE_FACTOR * bandwidth[k]:.3g} Hz): the replay interpolates the reference between samples (log "
            "faster, or excite more slowly)"
        )
    return rec


def reference_bandwidth(t: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``(N,)`` each reference's bandwidth [Hz]: the frequency below which :data:`BANDWIDTH_POWER` of the power of
    its velocity lies (0: it does not move): the differences on a uniform grid of the samples' median interval
    (the samples linearly interpolated onto it), the first and last :data:`TAPER` tapered, the difference's
    sinc response divided out.

    Args:
      t: ``(n,)`` sample times [s].
      reference: ``(n, N)`` references [m].
    """
    interval = float(np.median(np.diff(t)))
    grid = np.arange(int(np.floor((t[-1] - t[0]) / interval)) + 1) * interval + t[0]
    reference = np.asarray(reference, dtype=np.float64)
    uniform = np.stack([np.interp(grid, t, reference[:, k]) for k in range(reference.shape[1])], axis=1)
    step = np.diff(uniform, axis=0)
    out = np.zeros(step.shape[1])
    if step.shape[0] < 4:
        return out
    taper = max(1, int(TAPER * step.shape[0]))  # a Tukey window: a chirp's ends keep their weight
    window = np.ones(step.shape[0])
    window[:taper] = 0.5 * (1.0 - np.cos(np.pi * np.arange(taper) / taper))
    window[-taper:] = window[:taper][::-1]
    step = (step - step.mean(axis=0)) * window[:, None]
    frequencies = np.fft.rfftfreq(step.shape[0], interval)
    # A difference over h passes a velocity at f by sinc(f h): undone, so the power is the velocity's.
    power = np.cumsum((np.abs(np.fft.rfft(step, axis=0)) / np.sinc(frequencies * interval)[:, None]) ** 2, axis=0)
    for k in range(step.shape[1]):
        if power[-1, k] > 0:
            out[k] = frequencies[
                min(int(np.searchsorted(power[:, k], BANDWIDTH_POWER * power[-1, k])), power.shape[0] - 1)
            ]
    return out


def pressure_periods(pressure_t: np.ndarray, dt: float, n_sub: int) -> tuple[np.ndarray, np.ndarray]:
    """``(period (m,), at_end (m,))``: the control period whose last sample each pressure sample is at (-1: the
    start), and whether it is there within half a physics step ``dt`` [s] (``n_sub`` steps a period): the run
    loop sees the chamber pressures once a period, at its last sample, the start of its last physics step
    (t = j n_sub dt - dt for period j - 1: the fluid catches up one step behind MuJoCo, docs/modelling.md)."""
    t = np.asarray(pressure_t, dtype=np.float64)
    period_end = (t + dt) / (n_sub * dt)
    period = np.rint(period_end).astype(np.int64) - 1
    there = np.abs(period_end - np.rint(period_end)) * n_sub <= 0.5 + 1e-9
    start = np.abs(t) <= (0.5 + 1e-9) * dt  # the reset state
    period[start], there[start] = -1, True
    return period, there


def check_replay(
    rec: Recording, *, dt: float, rate_hz: float, sigma_position_m: float, drop_off_period_pressures: bool = False
) -> Recording:
    """The checks that need the run config: the start at rest, the pressures at control periods' last samples.

    Args:
      dt: the physics step (``sim.dt``) [s].
      rate_hz: the control rate (``learn.rate_hz``) [Hz].
      sigma_position_m: a position reading's noise [m] (``identify.sigma_position_m``).
      drop_off_period_pressures: drop the pressure samples not at a period's end (with a note) instead of refusing.

    Returns:
      ``rec``, less any pressure samples dropped.

    Raises:
      ConfigError: one line naming the recording, the sample's line and what is allowed.
    """
    tolerance = REST_SIGMAS * sigma_position_m
    allowed = f"allowed: within {REST_SIGMAS:g} identify.sigma_position_m ({tolerance:.3g} m)"
    for k in range(rec.n_rams):
        off = float(rec.position[0, k] - rec.reference[0, k])
        if abs(off) > tolerance:
            raise rec.refuse(
                f"{rec.where(0)}: ram{k + 1}_position_m is {off:+.4g} m from ram{k + 1}_reference_m at the first "
                f"sample; {allowed}: the replay starts at rest at the first reference (trim the recording to a start "
                "at rest)"
            )
        moved = abs(float(rec.position[1, k] - rec.position[0, k]))
        planned = abs(float(rec.reference[1, k] - rec.reference[0, k]))
        if moved > planned + tolerance:
            raise rec.refuse(
                f"{rec.where(1)}: ram{k + 1}_position_m moved {moved:.4g} m over the first interval, its reference "
                f"{planned:.4g} m; a rig at rest at the start lags its reference, {allowed} (trim the recording to "
                "a start at rest)"
            )
    if not rec.has_pressures:
        return rec
    n_sub = int(round(1.0 / (rate_hz * dt)))
    _, at_end = pressure_periods(rec.pressure_t, dt, n_sub)
    off_end = np.flatnonzero(~at_end)
    if off_end.size == 0:
        return rec
    if not drop_off_period_pressures:
        i = int(off_end[0])
        raise rec.refuse(
            f"{rec.where(i, True)}: a pressure sample at t={rec.pressure_t[i]:.6g} s is not at a control "
            f"period's last sample (learn.rate_hz={rate_hz:g}: every {n_sub * dt:g} s less one sim.dt={dt:g}, within "
            f"half of it); {off_end.size} of {at_end.size} pressure samples are not: the run loop reads the pressures "
            f"there; identify.drop_off_period_pressures=true compares the {at_end.size - off_end.size} that are"
        )
    return dataclasses.replace(
        rec,
        pressure_t=rec.pressure_t[at_end],
        pressure=rec.pressure[at_end],
        pressure_lines=rec.pressure_lines[at_end] if rec.pressure_lines.size else rec.pressure_lines,
        notes=(
            *rec.notes,
            f"{rec.key}: {off_end.size} of {at_end.size} pressure samples dropped, not at a control "
            "period's last sample (identify.drop_off_period_pressures)",
        ),
    )


def _load_mcap(path: Path, *, n_rams: int, cylinders: Sequence[str], trial: int) -> Recording:
    from mcap.reader import make_reader  # start-up: mcap only when a recording is read

    # Each field kept as packed doubles as it is read (a list of 600,000 decoded messages a ram is ~1 GB).
    ram_fields = ("t_s", "reference_m", "correction_m", "position_m", "load_cell_N")
    cylinder_fields = ("t_s", "cap_pressure_Pa", "rod_pressure_Pa")
    rams = {k: {f: array.array("d") for f in ram_fields} for k in range(n_rams)}
    pressures = {c: {f: array.array("d") for f in cylinder_fields} for c in range(len(cylinders))}
    topics_seen: set[str] = set()
    ram_topics = {f"/trial{trial}/ram{k + 1}": k for k in range(n_rams)}
    cyl_topics = {f"/trial{trial}/cylinder/{name}": c for c, name in enumerate(cylinders)}

    def keep(columns: dict[str, array.array], data: bytes) -> None:
        row = json.loads(data)
        for field, values in columns.items():
            value = row.get(field)
            values.append(math.nan if value is None else value)

    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is not None:
                topics_seen.update(c.topic for c in summary.channels.values())
            # Only the topics read (the reader then skips the others' chunks); in time order, which streams
            # chunk by chunk (the file's order reads the whole file into memory first: 1.2 GB for 10 minutes).
            wanted = None if summary is None else [*ram_topics, *cyl_topics]
            for _, channel, message in reader.iter_messages(topics=wanted):
                topics_seen.add(channel.topic)
                if channel.topic in ram_topics:
                    keep(rams[ram_topics[channel.topic]], message.data)
                elif channel.topic in cyl_topics:
                    keep(pressures[cyl_topics[channel.topic]], message.data)
    except Exception as exc:  # the reader raises many kinds on a damaged file
        raise ConfigError(f"recording={path}: not a readable MCAP file ({type(exc).__name__})") from None
    missing = [t for t, k in ram_topics.items() if not len(rams[k]["t_s"])]
    if missing:
        trials = sorted({t.split("/")[1] for t in topics_seen if t.startswith("/trial")})
        raise ConfigError(
            f"recording={path}: no {missing[0]} (identify.trial={trial}, rig of {n_rams} rams); it holds "
            f"{', '.join(trials) or 'no trials'}"
        )

    def column(columns: dict[str, array.array], field: str) -> np.ndarray:
        return np.frombuffer(columns[field], dtype=np.float64).copy()

    t = column(rams[0], "t_s")
    for k in range(1, n_rams):
        if len(rams[k]["t_s"]) != t.size or not np.allclose(column(rams[k], "t_s"), t):
            raise ConfigError(f"recording={path}: ram{k + 1}'s samples are not at ram1's times")
    stack = lambda field: np.stack([column(rams[k], field) for k in range(n_rams)], axis=1)  # noqa: E731
    pressure_t, pressure = np.zeros(0), np.zeros((0, len(cylinders), 2))
    if all(len(columns["t_s"]) for columns in pressures.values()):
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


def _load_csv(path: Path, *, n_rams: int, cylinders: Sequence[str], key: str, drop_nonfinite_rows: bool) -> Recording:
    where = f"{key}={path}"
    required, optional = csv_columns(n_rams, cylinders)
    with open(path, newline="") as f:
        reader = csv.reader(f)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise ConfigError(f"{where}: empty file") from None
        twice = sorted({h for h in header if header.count(h) > 1})
        if twice:
            raise ConfigError(f"{where}: line 1: column {twice[0]} given twice")
        missing = [c for c in required if c not in header]
        if missing:
            raise ConfigError(f"{where}: no column {missing[0]}; a CSV needs {', '.join(required)}")
        pressure_names = [f"{c}_{side}_pressure_Pa" for c in cylinders for side in ("cap", "rod")]
        if any(n in header for n in pressure_names) and not all(n in header for n in pressure_names):
            absent = next(n for n in pressure_names if n not in header)
            raise ConfigError(f"{where}: pressures of some cylinders but no column {absent}")
        ram_names = required[1:] + [c for c in optional if c.endswith("_correction_m") and c in header]
        if pressure_names[0] not in header:
            pressure_names = []
        used = ["t_s", *ram_names, *pressure_names]
        index = [header.index(c) for c in used]
        width = len(header)
        values: list[list[float]] = []
        lines: list[int] = []
        nonfinite: list[tuple[int, str, str]] = []  # (row, column, text)
        for row in reader:
            if not row:
                continue  # a blank line
            if len(row) != width:
                raise ConfigError(
                    f"{where}: line {reader.line_num}: {len(row)} fields; the header (line 1) has {width}"
                )
            cells = [row[i].strip() for i in index]
            try:
                parsed = [float(c) if c else math.nan for c in cells]
            except ValueError:
                column, text = next((c, v) for c, v in zip(used, cells) if v and not _is_number(v))
                raise ConfigError(f"{where}: line {reader.line_num}: {column}={text!r} is not a number") from None
            if not all(map(math.isfinite, parsed)):
                bad = next(((c, v) for c, v, x in zip(used, cells, parsed) if v and not math.isfinite(x)), None)
                if bad is not None:
                    nonfinite.append((len(values), *bad))
            values.append(parsed)
            lines.append(reader.line_num)
    if not values:
        raise ConfigError(f"{where}: no samples: the file holds only its header (line 1)")
    table = np.array(values, dtype=np.float64)
    line = np.array(lines, dtype=np.int64)
    n_ram = len(ram_names)
    ram_present = ~np.isnan(table[:, 1 : 1 + n_ram])
    pressure_present = ~np.isnan(table[:, 1 + n_ram :])
    empty = ~ram_present.any(axis=1) & ~pressure_present.any(axis=1)
    dropped = np.zeros(table.shape[0], dtype=bool)
    if nonfinite or empty.any():
        bad_rows = np.union1d([r for r, _, _ in nonfinite], np.flatnonzero(empty)).astype(np.int64)
        if not drop_nonfinite_rows:
            first = int(bad_rows[0])
            found = next(((c, v) for r, c, v in nonfinite if r == first), None)
            what = f"{found[0]}={found[1]!r} is not finite" if found else "no sample: every cell but t_s is empty"
            raise ConfigError(
                f"{where}: line {line[first]}: {what}; allowed: finite numbers (identify.drop_nonfinite_rows=true "
                f"drops the {bad_rows.size} rows with a non-finite cell or no sample)"
            )
        dropped[bad_rows] = True
    keep = ~dropped
    no_time = np.flatnonzero(keep & ~np.isfinite(table[:, 0]))
    if no_time.size:
        raise ConfigError(f"{where}: line {line[no_time[0]]}: t_s is empty; every row needs its time [s]")
    for present, names, kind in ((ram_present, ram_names, "ram"), (pressure_present, pressure_names, "pressure")):
        partial = np.flatnonzero(keep & present.any(axis=1) & ~present.all(axis=1))
        if partial.size:
            r = int(partial[0])
            empty_name = names[int(np.argmin(present[r]))]
            given = names[int(np.argmax(present[r]))]
            raise ConfigError(
                f"{where}: line {line[r]}: {empty_name} is empty but {given} is not; a row holds all the {kind} "
                "columns or none of them"
            )
    ram_rows = keep & ram_present.all(axis=1)
    col = {name: table[:, i] for i, name in enumerate(used)}
    zeros = np.zeros(table.shape[0])

    def ram(field: str) -> np.ndarray:
        return np.stack([col.get(f"ram{k}_{field}", zeros)[ram_rows] for k in range(1, n_rams + 1)], axis=1)

    pressure_t, pressure = np.zeros(0), np.zeros((0, len(cylinders), 2))
    pressure_rows = np.zeros(0, dtype=bool)
    if pressure_names:
        pressure_rows = keep & pressure_present.all(axis=1)
        pressure_t = col["t_s"][pressure_rows]
        pressure = table[pressure_rows, 1 + n_ram :].reshape(-1, len(cylinders), 2)
    notes: tuple[str, ...] = ()
    if dropped.any():
        gone = line[dropped]
        notes = (
            f"{key}: {gone.size} rows with a non-finite cell or no sample dropped (lines {gone[0]}-{gone[-1]}; "
            "identify.drop_nonfinite_rows): the reference is interpolated across them",
        )
    return Recording(
        t=col["t_s"][ram_rows],
        reference=ram("reference_m"),
        correction=ram("correction_m"),
        position=ram("position_m"),
        load_cell=ram("load_cell_N"),
        pressure_t=pressure_t,
        pressure=pressure,
        source=str(path),
        lines=line[ram_rows],
        pressure_lines=line[pressure_rows] if pressure_names else np.zeros(0, dtype=np.int64),
        notes=notes,
        key=key,
    )


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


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
