"""The one entry routine of every command (``train``, ``study``, ``compare``, ``deploy``).

Each app describes itself as an :class:`App`; :func:`main` does what every
command does the same way:

* ``-h`` / ``--help``: the app's usage, then every key with its default and
  meaning (:func:`hydromj.config.describe.help_text`); exit 0;
* ``--cfg job`` (Hydra's spelling; ``-c job`` too): print the composed config
  as YAML without running; exit 0;
* ``@FILE``: the ``key: value`` lines of a flat YAML mapping (such as
  ``hydromj.identify``'s ``identified.yaml``) as overrides in its place, so a
  later ``key=value`` wins; a file fitted under another physics step or
  control period than the run's (its ``# fitted under:`` comment) gets one
  warning line on stderr, and the run goes on;
* bad input (a key, a value, an outdir that cannot be written): one line on
  stderr naming the key and what is allowed; exit 2, nothing written;
* a diverging simulation or an error writing results: one line; exit 1;
* Ctrl-C (SIGINT, or SIGTERM where the app turns it into one): one line
  saying what is kept; exit 130.
"""

from __future__ import annotations

import dataclasses
import gc
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from omegaconf import DictConfig, OmegaConf

from hydromj import config as config_mod

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def end_process(status: int) -> NoReturn:
    """End a command's process with exit ``status``: what a ``python -m`` entry point calls last.

    Everything alive then lives until the process ends, so it is first moved out of the garbage
    collector's reach (``gc.freeze``): interpreter shutdown then skips its final collections over
    torch's, MuJoCo's, numba's and matplotlib's objects (~0.5 s of a command's wall time with torch
    loaded, ~0.2 s without). ``atexit`` handlers still run. Not for a process that goes on.
    """
    gc.freeze()
    sys.exit(status)


@dataclasses.dataclass(frozen=True)
class App:
    """A command and what differs between commands.

    Attributes:
      config_name: its schema (``hydromj.config.schema.APPS``).
      usage: what ``--help`` prints before the keys (the app module's docstring).
      run: does the work on the composed config and its rig, writing to the outdir; returns the exit status.
      default_outdir: where results go without ``outdir=``.
      check: the app's own checks of the composed config (raise ``ConfigError``).
      prepare_args: rewrites the arguments before composing (e.g. comma-separated lists).
      interrupted: what an interrupt keeps, for the one line printed then (given the outdir).
      write_failed: the same after an ``OSError`` while writing.
    """

    config_name: str
    usage: str
    run: Callable[[DictConfig, object, Path], int]
    default_outdir: Callable[[DictConfig], Path]
    check: Callable[[DictConfig], None] = lambda cfg: None
    prepare_args: Callable[[list[str]], list[str]] = lambda args: args
    interrupted: Callable[[Path], str] = lambda outdir: "interrupted; nothing written"
    write_failed: Callable[[Path], str] = lambda outdir: "nothing written"


def _wants_config(args: Sequence[str]) -> bool:
    return any(a in ("--cfg", "-c") or a.startswith("--cfg=") for a in args)


def _without_config_flag(args: list[str]) -> list[str]:
    out, skip = [], False
    for a in args:
        if skip:
            skip = False
            continue
        if a in ("--cfg", "-c"):
            skip = True  # its value: job / all
            continue
        if not a.startswith("--cfg="):
            out.append(a)
    return out


def _scalar(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if value is None:
        return "null"
    return str(value)


def expand_files(args: Sequence[str]) -> list[str]:
    """``@FILE`` -> the ``key=value`` overrides of the flat YAML mapping in FILE (``ConfigError`` naming it)."""
    out: list[str] = []
    for arg in args:
        if not arg.startswith("@"):
            out.append(arg)
            continue
        path = Path(arg[1:])
        try:
            tree = OmegaConf.to_container(OmegaConf.load(path))
        except FileNotFoundError:
            raise config_mod.ConfigError(f"{arg}: no such file") from None
        except Exception as exc:  # OmegaConf raises YAML errors of several kinds
            raise config_mod.ConfigError(f"{arg}: not a YAML mapping ({type(exc).__name__})") from None
        if not isinstance(tree, dict):
            raise config_mod.ConfigError(f"{arg}: not a mapping of key: value lines")
        for key, value in tree.items():
            key = str(key)
            if isinstance(value, dict):
                raise config_mod.ConfigError(f"{arg}: {key}: a flat mapping of dotted keys to values is needed")
            text = "[" + ",".join(_scalar(v) for v in value) + "]" if isinstance(value, list) else _scalar(value)
            out.append(f"{key}={text}")
    return out


FITTED_UNDER = "# fitted under:"
"""The comment of an ``@FILE`` (``identified.yaml``) that names the keys its values were fitted under (a comment:
the file stays a flat mapping of overrides), e.g. ``# fitted under: sim.dt=0.00125 hydraulics.control_period=0.0``."""
STEP_KEYS = ("sim.dt", "hydraulics.control_period")
"""The keys a fitted value depends on through the discretisation: the physics step and the P loop's hold [s]."""


def fitted_under(cfg: DictConfig) -> dict[str, float]:
    """``STEP_KEYS`` of ``cfg`` that it has: key -> value [s]."""
    found = {k: OmegaConf.select(cfg, k, default=None) for k in STEP_KEYS}
    return {k: float(v) for k, v in found.items() if v is not None}


def fitted_under_line(values: dict[str, float]) -> str:
    """The ``# fitted under:`` comment line of ``values`` (:func:`fitted_under`)."""
    return FITTED_UNDER + "".join(f" {k}={v!r}" for k, v in values.items())


def step_warnings(args: Sequence[str], cfg: DictConfig) -> list[str]:
    """One line for each ``@FILE`` of ``args`` fitted under other ``STEP_KEYS`` values than ``cfg``'s."""
    out = []
    now = fitted_under(cfg)
    for arg in args:
        if not arg.startswith("@"):
            continue
        try:
            lines = Path(arg[1:]).read_text().splitlines()
        except OSError:
            continue  # expand_files has refused it already
        for line in (x for x in lines if x.startswith(FITTED_UNDER)):
            then = {}
            for item in line[len(FITTED_UNDER) :].split():
                key, _, value = item.partition("=")
                try:
                    then[key] = float(value)
                except ValueError:
                    continue
            differ = [k for k in STEP_KEYS if k in then and k in now and not math.isclose(then[k], now[k])]
            if differ:
                out.append(
                    f"{arg} was fitted at {', '.join(f'{k}={then[k]:g}' for k in differ)}, this run has "
                    f"{', '.join(f'{k}={now[k]:g}' for k in differ)}: its lag-like values (spool frequency and "
                    "damping, load-cell filter) absorb the step's discretisation; refit at this step "
                    "(docs/identification.md)"
                )
    return out


def main(app: App, argv: Sequence[str] | None = None) -> int:
    """Run ``app`` on ``argv`` (default ``sys.argv[1:]``); returns the exit status (see the module docstring)."""
    from hydromj.hydraulics.cylinder import (
        SimulationDiverged,  # start-up: the compiled loop only once the config is valid
    )
    from hydromj.outputs import prepare_outdir  # start-up: only when results are written

    args = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in args):
        from hydromj.config.describe import help_text  # start-up: the schema's docstrings only for --help

        print(help_text(app.usage, app.config_name))
        return EXIT_OK
    show = _wants_config(args)
    try:
        run = config_mod.load(app.prepare_args(expand_files(_without_config_flag(args))), app.config_name)
        app.check(run.cfg)
    except config_mod.ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for line in step_warnings(args, run.cfg):
        print(f"warning: {line}", file=sys.stderr)
    if show:
        print(OmegaConf.to_yaml(run.cfg, resolve=True), end="")
        return EXIT_OK
    outdir = Path(run.cfg.outdir) if run.cfg.outdir else app.default_outdir(run.cfg)
    if not prepare_outdir(outdir):
        return EXIT_BAD_INPUT
    try:
        return app.run(run.cfg, run.rig, outdir)
    except config_mod.ConfigError as exc:  # found only once the work starts (a study resumed with other settings)
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SimulationDiverged as exc:
        print(f"error: simulation diverged: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:  # e.g. a full disk: what was finished before is untouched
        print(f"error: writing results to {outdir}: {exc.strerror or exc}; {app.write_failed(outdir)}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print(app.interrupted(outdir), file=sys.stderr)
        return EXIT_INTERRUPTED
