"""What an identification writes: ``identified.yaml``, the tables, and ``identify.png``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hydromj.identify.fit import FitResult

UNITS = {"position": "m", "load_cell": "N", "pressure": "Pa"}


def identified_yaml(result: FitResult, fitted_under: dict[str, float] | None = None) -> str:
    """A flat mapping from each fitted key (as in ``identify.params``) to its value, loadable as overrides;
    ``fitted_under`` (``cli.fitted_under``: the physics step and control period of the fit) as a comment, which
    a later run at another step warns about."""
    from hydromj.cli import fitted_under_line  # the line cli.step_warnings reads back

    lines = [
        "# Fitted by python -m hydromj.identify; load in a later run as @<this file> (key=value overrides).",
        "# Keys the recording did not identify are kept, marked; see identify.md for their uncertainty.",
    ]
    if fitted_under:
        lines += [
            "# The values hold at this physics step (lag-like ones absorb its discretisation): a run at another",
            "# step warns.",
            fitted_under_line(fitted_under),
        ]
    for row in result.table():
        note = "" if row["identified"] else f"  # not identified: {row['reason']}"
        lines.append(f"{row['key']}: {row['value']!r}{note}")
    return "\n".join(lines) + "\n"


def _number(value: float, digits: int = 4) -> str:
    return "-" if not math.isfinite(value) else f"{value:.{digits}g}"


def markdown(
    result: FitResult,
    validation: dict[str, dict[str, dict[str, float]]],
    sigma: dict[str, float],
    *,
    recording: str,
    window: str,
    truth: dict[str, float] | None = None,
) -> str:
    """The parameter table, the correlations and the validation table."""
    out = [
        f"# Identification of {recording}",
        "",
        f"Fit on {window}; {result.evaluations} batched simulations ({result.rigs} rigs) in {result.wall_s:.1f} s; "
        f"loss {result.loss_start:.4g} at the start, {result.loss:.4g} fitted.",
        "",
        "| key | start | fitted | sd | 95 % interval | " + ("truth | " if truth else "") + "identified |",
        "|---|---|---|---|---|" + ("---|" if truth else "") + "---|",
    ]
    for row in result.table():
        lo, hi = row["ci95"]
        cells = [
            row["key"],
            _number(row["start"]),
            _number(row["value"]),
            _number(row["sd"], 2)
            + (f" ({100 * row['relative_sd']:.2g} %)" if math.isfinite(row["relative_sd"]) else ""),
            f"{_number(lo)} - {_number(hi)}",
        ]
        if truth:
            cells.append(_number(truth.get(row["key"], math.nan)))
        cells.append("yes" if row["identified"] else f"no: {row['reason']}")
        out.append("| " + " | ".join(cells) + " |")
    out += step_table(result)
    keys = [p.key for p in result.free]
    out += ["", "Correlations:", "", "| | " + " | ".join(f"{i + 1}" for i in range(len(keys))) + " |"]
    out.append("|---|" + "---|" * len(keys))
    for i, key in enumerate(keys):
        out.append(f"| {i + 1} {key} | " + " | ".join(_number(v, 2) for v in result.correlation[i]) + " |")
    out += [
        "",
        "Validation: rms error per signal, in its unit and in units of its sensor noise (sigma):",
        "",
        "| signal | sigma | start, fit window | fitted, fit window | start, held out | fitted, held out |",
        "|---|---|---|---|---|---|",
    ]
    for name in sigma:
        cells = [f"{name} [{UNITS[name]}]", _number(sigma[name], 3)]
        for machine, part in (("start", "fit"), ("fitted", "fit"), ("start", "held_out"), ("fitted", "held_out")):
            value = validation.get(part, {}).get(machine, {}).get(name, math.nan)
            cells.append(f"{_number(value, 3)} ({value / sigma[name]:.2f})" if math.isfinite(value) else "-")
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def step_table(result: FitResult) -> list[str]:
    """The discretisation's share of each sd (``step_share.with_step_bias``): markdown lines, none if not checked."""
    if result.step_shift_z.size == 0:
        return []
    from hydromj.identify.fit import STEP_BIAS_FACTOR

    h2 = result.half_step_s
    out = [
        "",
        f"The physics step's share: each value refit at half the step (sim.dt {_number(2 * h2)} -> {_number(h2)} s); "
        f"its bias at this step estimated as {STEP_BIAS_FACTOR:g} x the move (first order), added to the noise's sd:",
        "",
        "| key | fitted | at half the step | bias estimate | noise sd | sd with the step |",
        "|---|---|---|---|---|---|",
    ]
    for row in result.table():
        cells = [row["key"], _number(row["value"]), _number(row["value_half_step"])]
        cells += [_number(row["step_bias"], 2), _number(row["noise_sd"], 2), _number(row["sd"], 2)]
        out.append("| " + " | ".join(cells) + " |")
    return out


def plot(
    path: Path,
    observed: dict[str, tuple[np.ndarray, np.ndarray]],
    predicted: dict[str, dict[str, np.ndarray]],
    reference: tuple[np.ndarray, np.ndarray],
    sigma: dict[str, float],
    split_s: float | None,
    result: FitResult,
) -> None:
    """``identify.png``: the recording against the start and the fitted machine, residuals, correlations.

    Args:
      observed: signal -> (times, values (samples, channels)).
      predicted: ``start`` / ``fitted`` -> signal -> ``(samples, channels)``.
      reference: (times, ``(n, N)``) the recorded references, for the tracking errors.
      split_s: where the held-out part begins (None: validated on another recording).
    """
    import matplotlib  # start-up: matplotlib only when plotting

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # start-up: matplotlib only when plotting

    names = list(observed)
    end = max(float(t[-1]) for t, _ in observed.values() if t.size)
    focus = (split_s - 1.5, split_s + 0.5) if split_s is not None and split_s < end else (end - 2.0, end)
    fig, axes = plt.subplots(len(names) + 1, 2, figsize=(13, 3.0 * (len(names) + 1)), squeeze=False)
    colours = {"recorded": "black", "start": "tab:orange", "fitted": "tab:blue"}
    for row, name in enumerate(names):
        t, values = observed[name]
        ax = axes[row, 0]
        shown = values[:, 0]
        label = {"position": "ram 1 tracking error [mm]", "load_cell": "ram 1 load cell [N]"}.get(
            name, "cylinder 1 cap pressure [MPa]"
        )
        scale = {"position": 1e3, "load_cell": 1.0, "pressure": 1e-6}[name]
        offset = np.interp(t, *_first(reference)) if name == "position" else 0.0
        ax.plot(t, scale * (shown - offset), color=colours["recorded"], lw=0.8, label="recorded")
        for machine in ("start", "fitted"):
            ax.plot(t, scale * (predicted[machine][name][:, 0] - offset), color=colours[machine], lw=0.8, label=machine)
        ax.set_ylabel(label)
        ax.set_xlim(*focus)
        ax.legend(loc="upper left", fontsize=8)
        ax = axes[row, 1]
        for machine in ("start", "fitted"):
            residual = (predicted[machine][name] - values) / sigma[name]
            ax.plot(t, residual[:, 0], color=colours[machine], lw=0.6, label=machine)
        ax.set_ylabel(f"{name} residual / sigma")
        ax.axhline(0.0, color="grey", lw=0.5)
        for ax in axes[row]:
            if split_s is not None:
                ax.axvspan(split_s, t[-1] if t.size else split_s, color="grey", alpha=0.12, lw=0)
            ax.set_xlabel("t [s]")
    ax = axes[-1, 0]
    ax.semilogy(np.arange(1, len(result.history) + 1), result.history, "o-", ms=3)
    ax.set_xlabel("batched simulation")
    ax.set_ylabel("best loss")
    ax = axes[-1, 1]
    corr = np.nan_to_num(result.correlation, nan=0.0)
    image = ax.imshow(corr, vmin=-1, vmax=1, cmap="RdBu_r")
    keys = [p.key.rsplit(".", 1)[-1] for p in result.free]
    ax.set_xticks(range(len(keys)), keys, rotation=30, ha="right", fontsize=7)
    ax.set_yticks(range(len(keys)), keys, fontsize=7)
    for (i, j), v in np.ndenumerate(result.correlation):
        ax.text(j, i, "-" if not math.isfinite(v) else f"{v:.2f}", ha="center", va="center", fontsize=7)
    fig.colorbar(image, ax=ax, fraction=0.04)
    ax.set_title("correlation of the fitted parameters", fontsize=9)
    fig.suptitle(
        "recording (black), start (orange), fitted (blue); left: 2 s about the held-out start, right: all; "
        "shaded: held out",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _first(reference: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    t, values = reference
    return t, values[:, 0]


def rms_by_part(
    observed: dict[str, tuple[np.ndarray, np.ndarray]], predicted: dict[str, np.ndarray], split_s: float
) -> dict[str, dict[str, float]]:
    """``{"fit": {signal: rms}, "held_out": {...}}`` of one machine's prediction ``signal -> (samples, channels)``."""
    out: dict[str, dict[str, float]] = {"fit": {}, "held_out": {}}
    for name, (t, values) in observed.items():
        error = predicted[name] - values
        for part, mask in (("fit", t < split_s), ("held_out", t >= split_s)):
            if mask.any():
                out[part][name] = float(np.sqrt(np.mean(error[mask] ** 2)))
    return out


def summary(result: FitResult, extra: dict[str, Any]) -> dict[str, Any]:
    """``identify.json``'s content."""
    return {
        "parameters": result.table(),
        "correlation": {"keys": [p.key for p in result.free], "matrix": result.correlation.tolist()},
        "loss_start": result.loss_start,
        "loss": result.loss,
        "evaluations": result.evaluations,
        "rigs_simulated": result.rigs,
        "fit_wall_s": result.wall_s,
        **extra,
    }


def one_line(rows: Sequence[dict[str, Any]]) -> str:
    """The fitted values, one per line, for the terminal."""
    return "\n".join(
        f"  {r['key']} = {r['value']:.6g} +/- {r['sd']:.2g}"
        + ("" if r["identified"] else f"   (not identified: {r['reason']})")
        for r in rows
    )


def samples_markdown(samples: dict[str, dict[str, int]], *, held_out: bool) -> str:
    """How many samples of each signal were recorded and compared (``identify.md``).

    Args:
      samples: :attr:`hydromj.identify.run.Identification.samples`.
      held_out: validated on the recording's held-out end (False: on a second recording, whose samples are
        counted after a ``+``).
    """
    where = "held out" if held_out else "validation recording"
    out = [
        "",
        "Samples of each signal (sample times; each holds its channels' values):",
        "",
        f"| signal | channels | recorded | compared in the fit | compared in the {where} | not compared |",
        "|---|---|---|---|---|---|",
    ]
    for name, n in samples.items():
        recorded = f"{n['recorded']}" + ("" if held_out else f" + {n['validation_recorded']}")
        out.append(
            f"| {name} | {n['channels']} | {recorded} | {n['fitted']} | {n['validated']} | {n['not_compared']} |"
        )
    return "\n".join(out) + "\n"
