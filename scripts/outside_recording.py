"""A recording of the paper's simulation rig made by a simulator that is not hydromj, for identification.

The simulator is ``tests/coupled_reference.py``: the paper's two-ram rig as one ODE written from the
paper's equations (Eqs. 1-3, 10, Table 1; nothing of hydromj imported), integrated by scipy's DOP853 at
rtol 1e-10 interval by interval under a digital P loop at 1 kHz. Some values are hidden from the
identification (the machine differs from Table 1): ram 1's spool gain x1.35, ram 2's x0.72, the bulk
modulus x0.55, an internal leakage of 4e-12 m^3/(s Pa), the spool's natural frequency x0.7 (660 rad/s).
The excitation is ``task=chirp``'s sweep (8 mm, 0.2 -> 8 Hz over 20 s, every ram the same about its
rest position); the log is 200 Hz (the pressures 1 kHz, on their own rows) with sensor noise and
quantisation, written in the CSV layout of
``docs/identification.md`` (positions and references along the rig's x, the load cells, both cylinders'
chamber pressures). Usage::

    python scripts/outside_recording.py runs/outside.csv          # ~2-4 min
    python -m hydromj.identify recording=runs/outside.csv task=chirp hydraulics.control_period=0.001 \\
        identify.drop_off_period_pressures=true \\
        'identify.params=[rig.cylinders.ram1_cylinder.spool_gain,rig.cylinders.ram2_cylinder.spool_gain,hydraulics.bulk_modulus,hydraulics.internal_leakage:0:1e-11,hydraulics.spool_natural_frequency]'

``TRUTH`` below holds the hidden values (the fit's answer key).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from coupled_reference import PaperRig, simulate  # noqa: E402

TABLE1 = PaperRig()
HIDDEN = dataclasses.replace(
    TABLE1,
    spool_gain_ratio=(1.35, 0.72),
    bulk_modulus=0.55 * TABLE1.bulk_modulus,
    internal_leakage=4e-12,
    spool_natural_frequency=0.7 * TABLE1.spool_natural_frequency,
)
TRUTH = {
    "rig.cylinders.ram1_cylinder.spool_gain": TABLE1.spool_gain * 1.35,
    "rig.cylinders.ram2_cylinder.spool_gain": TABLE1.spool_gain * 0.72,
    "hydraulics.bulk_modulus": HIDDEN.bulk_modulus,
    "hydraulics.internal_leakage": HIDDEN.internal_leakage,
    "hydraulics.spool_natural_frequency": HIDDEN.spool_natural_frequency,
}
"""The hidden values [SI], by the identification's keys."""

RATE_HZ = 200.0
PRESSURE_RATE_HZ = 1000.0
CONTROL_PERIOD = 1e-3  # s: the digital P loop
AMPLITUDE, F0, F1, DURATION = 0.008, 0.2, 8.0, 20.0  # task=chirp
NOISE = {"position": 2e-6, "encoder_step": 1e-6, "load_cell": 0.2, "adc_N": 0.01, "pressure": 0.02e6}
"""Sensor noise sd and quantisation steps [m, m, N, N, Pa]."""


def sweep(t: float) -> float:
    """The chirp's excursion along x [m] at ``t`` [s]: ``hydromj.reference.chirp``'s linear sweep."""
    return AMPLITUDE * math.sin(2.0 * math.pi * (F0 * t + 0.5 * (F1 - F0) / DURATION * t * t))


def record(path: Path, seed: int = 0) -> None:
    """Simulate the hidden machine and write its 200 Hz log to ``path`` (CSV)."""
    times = np.arange(round(DURATION * RATE_HZ) + 1) / RATE_HZ
    rest = (0.24, 0.24)  # each ram's stroke at its rest position (x1 = 0.24 m, x2 = 0.36 m)

    def references(t: float) -> tuple[float, float]:
        s = sweep(t)
        return rest[0] + s, rest[1] - s  # both rods move the same way along x; ram 2 is mirrored

    p_times = np.arange(round(DURATION * PRESSURE_RATE_HZ) + 1) / PRESSURE_RATE_HZ
    xp = simulate(HIDDEN, references, rest, p_times, control_period=CONTROL_PERIOD)
    x = xp[:: round(PRESSURE_RATE_HZ / RATE_HZ)]
    rng = np.random.default_rng(seed)
    d = HIDDEN.base_distance

    def encoder(value: np.ndarray) -> np.ndarray:
        noisy = value + rng.normal(0.0, NOISE["position"], value.shape)
        return np.round(noisy / NOISE["encoder_step"]) * NOISE["encoder_step"]

    tension = HIDDEN.spring_k * (d - x[:, 0] - x[:, 1] - HIDDEN.spring_free_length)
    cell = np.round((tension + rng.normal(0.0, NOISE["load_cell"], tension.shape)) / NOISE["adc_N"]) * NOISE["adc_N"]
    columns = {
        "t_s": times,
        "ram1_reference_m": np.array([0.24 + sweep(t) for t in times]),
        "ram2_reference_m": np.array([0.36 + sweep(t) for t in times]),
        "ram1_position_m": encoder(x[:, 0]),
        "ram2_position_m": encoder(d - x[:, 1]),
        "ram1_load_cell_N": cell,
        "ram2_load_cell_N": cell,
    }
    # The pressures on their own rows, logged at PRESSURE_RATE_HZ (a DAQ's analogue channels).
    pressures = {}
    for i in range(2):
        for side, j in (("cap", 4), ("rod", 5)):
            pressures[f"ram{i + 1}_cylinder_{side}_pressure_Pa"] = xp[:, j + 4 * i] + rng.normal(
                0.0, NOISE["pressure"], len(p_times)
            )
    header = list(columns) + list(pressures)
    rows = [(t, [f"{v[k]:.9g}" for v in columns.values()] + [""] * len(pressures)) for k, t in enumerate(times)]
    rows += [(t, [""] * len(columns) + [f"{v[k]:.9g}" for v in pressures.values()]) for k, t in enumerate(p_times)]
    rows.sort(key=lambda row: (row[0], row[1][0] == ""))  # by time; at a shared time the ram row first
    lines = [",".join(header)] + [",".join([f"{t:.9g}", *cells[1:]]) for t, cells in rows]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("path", type=Path, help="the CSV to write")
    parser.add_argument("--seed", type=int, default=0, help="the sensor noise's seed")
    args = parser.parse_args(argv)
    record(args.path, args.seed)
    print(f"wrote {args.path}; hidden values: " + ", ".join(f"{k}={v:.6g}" for k, v in TRUTH.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
