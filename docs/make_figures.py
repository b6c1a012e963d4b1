"""Regenerate ``reward_shapes.png``, the one figure under docs/ that no command writes.

    python docs/make_figures.py [--out DIR]     # default: beside this file

Every other figure here is written by a command into its ``outdir`` and copied over: ``fig6.png``,
``fig8.png`` and ``hidden_sweep.png`` by the studies, the ``exp_fig*`` and ``sine_learning_run.png`` run
figures by ``python -m hydromj.train`` (the reproduction tutorial, docs/tutorials/reproduce.md, lists each
command), ``compare.png`` and ``learning_curves.png`` by ``python -m hydromj.compare``.
"""

import argparse
from pathlib import Path

from hydromj.plotting import plot_reward_shapes

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(__file__).resolve().parent), help="folder to write to")
    out = Path(parser.parse_args().out)
    plot_reward_shapes(out / "reward_shapes.png")
    print(f"wrote {out / 'reward_shapes.png'}")
