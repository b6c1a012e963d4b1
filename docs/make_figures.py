"""Regenerate the figures under docs/: ``python docs/make_figures.py``."""

from pathlib import Path

from hydromj.plotting import plot_reward_shapes

if __name__ == "__main__":
    here = Path(__file__).resolve().parent
    plot_reward_shapes(here / "reward_shapes.png")
    print(f"wrote {here / 'reward_shapes.png'}")
