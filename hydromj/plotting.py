"""Figures in the style of the paper's Figs. 5 and 7 (force, corrections, errors).

Drawn on ``matplotlib.figure.Figure`` objects, never through ``pyplot``, so
the library neither picks a backend nor touches global plotting state.
"""

from __future__ import annotations

import io
import os
import pickle
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np


def load_matplotlib() -> None:
    """Import what drawing and saving a figure needs (~0.4 s), for a caller with time to spare now
    (a study's parent while its workers compute)."""
    import matplotlib.backends.backend_agg  # noqa: F401  start-up: matplotlib only when a figure is drawn
    import matplotlib.figure  # noqa: F401


def _figure(rows: int, cols: int, *, constrained: bool = True, **kwargs):
    from matplotlib.figure import Figure  # start-up: matplotlib only when a figure is drawn

    fig = Figure(figsize=kwargs.pop("figsize"), constrained_layout=constrained)
    return fig, fig.subplots(rows, cols, **kwargs)


def _ram_colours(n: int) -> list:
    from matplotlib import colormaps  # start-up: matplotlib only when a figure is drawn

    if n <= 10:
        return [colormaps["tab10"](i) for i in range(n)]
    return [colormaps["viridis"](i / max(n - 1, 1)) for i in range(n)]


def plot_run(
    trace: dict[str, np.ndarray],
    phases: Sequence[tuple[str, float, float]],
    path: Path,
    title: str,
    *,
    cylinder_names: Sequence[str] = (),
    position_label: str = "position",
    events: Sequence[dict] = (),
) -> None:
    """Write a PNG of one trial: force, positions, corrections, tracking errors (and chamber pressures) vs time.

    Args:
      trace: arrays of :meth:`hydromj.runner.TraceRecorder.arrays`; trial 0 is drawn.
      phases: ``(name, t_start_s, t_end_s)`` windows, marked (1), (2), (3) as in the paper.
      path: PNG file to write.
      title: figure title.
      cylinder_names: with names given, a last panel draws each cylinder's chamber pressures.
      position_label: what the agents' coordinate is (an arm's grasp along the bar).
      events: faults that hit this trial (``hydromj.faults.trace_events``): shaded and named on every panel.
    """
    t = trace["t"]
    learning = len(phases) > 1
    pressures = trace.get("pressures") if cylinder_names else None
    rows = (4 if learning else 3) + (pressures is not None)
    height_in = 2.3 * rows
    # Fixed margins (inches) instead of a layout engine: a layout engine draws the figure twice more.
    fig, axes = _figure(rows, 1, constrained=False, figsize=(9, height_in), sharex=True)
    fig.subplots_adjust(left=0.95 / 9, right=1 - 0.15 / 9, bottom=0.5 / height_in, top=1 - 0.6 / height_in, hspace=0.18)
    ax = iter(axes)
    n_rams = trace["position"].shape[-1]
    colours = _ram_colours(n_rams)

    a = next(ax)
    springs = trace["springs"][:, 0]
    for j in range(springs.shape[1]):
        label = "object F" if springs.shape[1] == 1 else f"spring {j + 1}"
        a.plot(t, springs[:, j], lw=0.8, color="k" if springs.shape[1] == 1 else colours[j], label=label)
    measured = trace["force"][:, 0, 0]
    if springs.shape[1] > 1 or not np.array_equal(measured, springs[:, 0]):
        a.plot(t, measured, lw=0.7, ls="--", color="0.45", label="ram 1 load cell (as measured)")
        a.legend(loc="upper right", ncol=4, fontsize=7)
    a.axhline(0, color="0.6", lw=0.5)
    a.set_ylabel("object force F [N]\n(tension > 0)")

    a = next(ax)
    for r, color in enumerate(colours):
        a.plot(t, 1e3 * trace["reference"][:, 0, r], lw=0.8, ls="--", color=color, label=f"$x_{r + 1}^d$")
        a.plot(t, 1e3 * trace["position"][:, 0, r], lw=0.8, color=color, label=f"$x_{r + 1}$")
    a.set_ylabel(f"{position_label} [mm]")
    a.legend(loc="upper right", ncol=min(2 * n_rams, 8), fontsize=7)

    if learning:
        a = next(ax)
        for r, color in enumerate(colours):
            a.plot(t, 1e3 * trace["correction"][:, 0, r], lw=0.6, color=color, label=rf"$\Delta x_{r + 1}$")
        a.set_ylabel("correction [mm]")
        a.legend(loc="upper right", ncol=min(n_rams, 8), fontsize=7)

    a = next(ax)
    for r, color in enumerate(colours):
        a.plot(t, 1e3 * trace["tracking_error"][:, 0, r], lw=0.8, color=color, label=f"$x_{r + 1}^d - x_{r + 1}$")
    a.set_ylabel("tracking error [mm]")
    a.legend(loc="upper right", ncol=min(n_rams, 8), fontsize=7)

    if pressures is not None:
        a = next(ax)
        cyl_colours = _ram_colours(len(cylinder_names))
        for c, (name, color) in enumerate(zip(cylinder_names, cyl_colours)):
            a.plot(t, pressures[:, 0, c, 0] / 1e6, lw=0.7, color=color, label=f"{name} P1")
            a.plot(t, pressures[:, 0, c, 1] / 1e6, lw=0.7, ls="--", color=color)
        a.set_ylabel("chamber pressure [MPa]\n(solid P1, dashed P2)")
        a.legend(loc="upper right", ncol=3, fontsize=6)
    axes[-1].set_xlabel("time [s]")

    for a in axes:
        for i, (_name, t0, _t1) in enumerate(phases):
            if i:
                a.axvline(t0, color="0.4", lw=0.8, ls=":")
    for i, (name, t0, t1) in enumerate(phases):
        axes[0].annotate(
            f"({i + 1}) {name}",
            xy=((t0 + t1) / 2, 1.02),
            xycoords=("data", "axes fraction"),
            ha="center",
            va="bottom",
            fontsize=8,
        )
    for k, event in enumerate(events):
        t0, t1 = float(event["start_s"]), max(float(event["end_s"]), float(event["start_s"]) + 0.05)
        for a in axes:
            a.axvspan(t0, t1, color="tab:red", alpha=0.15, lw=0)
        axes[0].annotate(
            f"fault: {event['kind']} (ram {event['ram']})",
            xy=(t0, 0.97 - 0.1 * (k % 4)),
            xycoords=("data", "axes fraction"),
            ha="left",
            va="top",
            fontsize=7,
            color="tab:red",
        )
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=110)


def plot_reward_shapes(path: Path, max_force: float = 100.0) -> None:
    """Write a PNG of every reinforcement shape r(|F|) of ``reward.REWARD_SHAPES`` (Fig. 4)."""
    from hydromj.agents.reward import REWARD_SHAPES, reward  # start-up: each agent module only when that agent is built

    f = np.linspace(0.0, 1.1 * max_force, 1101)
    fig, axes = _figure(1, 2, figsize=(9, 3.4))
    for name in REWARD_SHAPES:
        r = reward(f, shape=name, max_force=max_force)
        label = name + (" (default)" if name == "sqrt" else "")
        axes[0].plot(f, r, label=label)
        axes[1].plot(f, r, label=label)
    axes[0].set_xlabel("|F| [N]")
    axes[0].set_ylabel("reinforcement r")
    axes[0].set_title(f"r(|F|), F_max = {max_force:g} N")
    axes[1].set_xlim(0, 0.15 * max_force)
    axes[1].set_xlabel("|F| [N]")
    axes[1].set_title("near zero")
    axes[0].legend()
    for a in axes:
        a.grid(alpha=0.3)
    fig.savefig(path, dpi=110)


def plot_study(summary: dict, outdir: Path, cfg, rows: list[dict] | None = None) -> list[Path]:
    """Write a study's figure(s) in the paper's form; returns the PNG paths.

    ``scatter`` (Figs. 6 and 8): per-trial rms F and c1 of the metric phase,
    trials in sequence. ``sweep`` (Sec. 4.1): rms-force reduction vs the swept
    value, median with quartiles and extremes. ``table``: a bar chart of
    ``rows`` (:func:`hydromj.montecarlo.condition_rows`).
    """
    phase = summary["metric_phase"]
    written = []
    if cfg.study.figure == "scatter":
        for cond in summary["conditions"]:
            pt = cond["per_trial"]
            sharing = np.asarray(pt.get(f"{phase}.sharing", [[np.nan, np.nan]]), dtype=float)
            n_rams = sharing.shape[1]
            key = "rms_force_N" if n_rams == 2 else "internal_rms_force_N"
            rms = np.asarray(pt[f"{phase}.{key}"], dtype=float)
            trial = np.arange(len(rms))
            fig, axes = _figure(2, 1, figsize=(8, 6), sharex=True)
            axes[0].scatter(trial, rms, s=6, color="k")
            axes[0].axhline(np.median(rms), color="tab:red", lw=1, label=f"median {np.median(rms):.2f} N")
            axes[0].set_ylabel(f"rms F, {phase} [N]" if n_rams == 2 else f"internal rms F, {phase} [N]")
            axes[0].set_yscale("log")
            axes[0].legend(loc="upper right", fontsize=8)
            if n_rams == 2:
                c1 = np.asarray(
                    [np.nan if v is None else v for v in pt.get(f"{phase}.c1", [None] * len(rms))], dtype=float
                )
                axes[1].scatter(trial, c1, s=6, color="k")
                for level in (0.3, 0.7):
                    axes[1].axhline(level, color="0.5", lw=0.8, ls="--")
                inside = np.mean((c1 >= 0.3) & (c1 <= 0.7))
                axes[1].set_ylabel("c1 (Eq. 13)")
                axes[1].set_title(f"{100 * inside:.0f} % of trials with c1 in [0.3, 0.7]", fontsize=9)
            else:
                target = np.asarray(pt.get(f"{phase}.sharing_target"), dtype=float).mean(axis=0)
                for i, colour in enumerate(_ram_colours(n_rams)):
                    axes[1].scatter(trial, sharing[:, i], s=5, color=colour, label=f"c{i + 1}")
                    axes[1].axhline(target[i], color=colour, lw=0.8, ls="--")
                ok = np.mean(np.asarray(pt[f"{phase}.sharing_ok"], dtype=float))
                axes[1].set_ylabel("share c_i (dashed: c_i*)")
                axes[1].legend(loc="upper right", ncol=n_rams, fontsize=7)
                axes[1].set_title(
                    f"{100 * ok:.0f} % of trials sharing well (every c_i / c_i* in [0.6, 1.4])", fontsize=9
                )
            axes[1].set_ylim(0, 1)
            axes[1].set_xlabel("trial")
            runaways = cond.get("runaways", 0)
            fig.suptitle(
                f"study {summary['study']}: {len(rms)} trials, {phase} window; runaways {runaways}, "
                f"safety interventions {cond.get('reinits_total', 0)}",
                fontsize=10,
            )
            path = outdir / (
                f"{summary['study']}.png"
                if len(summary["conditions"]) == 1
                else f"{summary['study']}_{cond['label']}.png"
            )
            fig.savefig(path, dpi=110)
            written.append(path)
    elif cfg.study.figure == "table":
        assert rows is not None, "a table figure needs the condition rows"
        y = np.arange(len(rows))[::-1]
        labels = [r["condition"] for r in rows]
        from matplotlib.ticker import NullFormatter  # start-up: matplotlib only when a figure is drawn

        fig, axes = _figure(1, 4, figsize=(15, 0.32 * len(rows) + 1.6), sharey=True)
        rms_med = np.array([r["rms_median_N"] for r in rows])
        err = np.array([[r["rms_median_N"] - r["rms_q1_N"], r["rms_q3_N"] - r["rms_median_N"]] for r in rows]).T
        axes[0].barh(y, rms_med, xerr=err, color="tab:blue", alpha=0.7, error_kw={"lw": 0.8})
        axes[0].set_xscale("log")
        axes[0].set_xlabel(f"internal rms F, {phase} [N]\n(median, quartiles)")
        axes[0].set_yticks(y, labels, fontsize=7)
        axes[1].barh(y, [r["peak_max_N"] for r in rows], color="0.8", label="max")
        axes[1].barh(y, [r["peak_median_N"] for r in rows], color="tab:orange", label="median")
        axes[1].set_xscale("log")
        axes[1].set_xlabel("peak internal F, learning + exploit [N]")
        axes[1].legend(fontsize=7, loc="lower right")
        for a in axes[:2]:
            a.xaxis.set_minor_formatter(NullFormatter())
        axes[2].barh(y, [r["runaways"] for r in rows], color="tab:red")
        axes[2].set_xlim(0, max(r["trials"] for r in rows))
        axes[2].set_xlabel("trials with a runaway")
        axes[3].barh(y, [max(r["interventions"], 0.5) for r in rows], color="tab:green")
        axes[3].set_xscale("log")
        axes[3].set_xlabel("safety interventions (all trials)")
        for k, r in enumerate(rows):
            axes[3].annotate(
                f"{r['interventions']}",
                xy=(max(r["interventions"], 0.5), y[k]),
                xytext=(2, 0),
                textcoords="offset points",
                va="center",
                fontsize=6,
            )
        fig.suptitle(f"study {summary['study']}", fontsize=10)
        path = outdir / f"{summary['study']}.png"
        fig.savefig(path, dpi=110)
        written.append(path)
    else:
        swept: list[float] = []
        med, q1, q3, lo, hi, mean = [], [], [], [], [], []
        for cond in summary["conditions"]:
            values = np.asarray(cond["per_trial"]["rms_reduction_pct"], dtype=float)
            swept.append(next(iter(cond["values"].values())))
            med.append(np.median(values))
            q1.append(np.percentile(values, 25))
            q3.append(np.percentile(values, 75))
            lo.append(values.min())
            hi.append(values.max())
            mean.append(values.mean())
        xs = np.asarray(swept, dtype=float)
        fig, ax = _figure(1, 1, figsize=(7, 4))
        ax.fill_between(xs, q1, q3, color="tab:blue", alpha=0.25, label="quartiles")
        ax.plot(xs, med, "o-", color="tab:blue", label="median")
        ax.plot(xs, mean, "s--", color="tab:green", ms=4, label="mean")
        ax.plot(xs, lo, ":", color="0.4", lw=0.8, label="min / max")
        ax.plot(xs, hi, ":", color="0.4", lw=0.8)
        ax.axhline(65, color="tab:red", lw=0.8, ls="--", label="paper: >= 65 % at 10")
        ax.set_xlabel(cfg.study.sweep_label or ", ".join(cfg.study.sweep_keys))
        ax.set_ylabel(f"rms F reduction over {phase} [%]\n(vs P-only baseline)")
        ax.set_ylim(min(0.0, float(np.min(lo))), 100)
        ax.legend(fontsize=8, loc="lower right")
        ax.set_title(f"study {summary['study']}: {summary['conditions'][0]['trials']} trials per point", fontsize=10)
        path = outdir / f"{summary['study']}.png"
        fig.savefig(path, dpi=110)
        written.append(path)
    return written


class PlotProcess:
    """:func:`plot_run` in a helper process started early, so that matplotlib's import overlaps the run.

    The helper (``python -m hydromj.plotting``) imports matplotlib and draws a
    throw-away figure while this process composes the config and simulates;
    :meth:`plot_run` then hands it the trace through a pipe and waits for the
    PNG. If the helper cannot start, fails or is gone, the figure is drawn in
    this process instead, so the result is the same file either way. Use as a
    context manager: an unused helper is stopped on exit.
    """

    def __init__(self) -> None:
        env = dict(os.environ)
        package_root = str(Path(__file__).resolve().parents[1])
        env["PYTHONPATH"] = os.pathsep.join(p for p in (package_root, env.get("PYTHONPATH")) if p)
        try:
            self._proc: subprocess.Popen | None = subprocess.Popen(
                [sys.executable, "-m", "hydromj.plotting"],
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                env=env,
            )
        except OSError:
            self._proc = None

    def plot_run(self, *args, **kwargs) -> None:
        """Same arguments as :func:`plot_run`; returns once the PNG is written."""
        proc, self._proc = self._proc, None
        if proc is not None:
            try:
                proc.communicate(pickle.dumps((args, kwargs), protocol=pickle.HIGHEST_PROTOCOL), timeout=600)
                if proc.returncode == 0:
                    return
            except (OSError, subprocess.TimeoutExpired):
                proc.kill()
                proc.wait()
        plot_run(*args, **kwargs)

    def close(self) -> None:
        """Stop the helper if it was not used."""
        proc, self._proc = self._proc, None
        if proc is not None:
            proc.kill()
            proc.communicate()

    def __enter__(self) -> PlotProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _serve() -> int:
    """The helper of :class:`PlotProcess`: warm matplotlib up, then draw the one figure read from stdin."""

    figure, axes = _figure(1, 1, figsize=(2, 1))  # imports matplotlib, its fonts and the PNG writer now
    axes.plot([0, 1], [0, 1], label="warm-up")
    axes.legend()
    figure.savefig(io.BytesIO(), format="png", dpi=20)
    data = sys.stdin.buffer.read()
    if not data:
        return 0
    args, kwargs = pickle.loads(data)
    plot_run(*args, **kwargs)
    return 0


if __name__ == "__main__":
    sys.exit(_serve())
