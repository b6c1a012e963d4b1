"""Train a standard deep-RL agent (Stable-Baselines3 SAC) on ``hydromj/DualRam-v0``.

    pip install stable-baselines3
    python examples/sb3_sac.py --steps 20000

One centralised agent chooses both rams' corrections from their force
histories; the episode is the paper's protocol after the P-only baseline
(learning + exploit phases, 4000 control periods at 100 Hz). The script
trains for ``--steps`` control periods, then runs one deterministic episode
and prints the rms object force over its last 10 s next to the P-only
baseline rms, so the agent's effect is measured, not assumed.
"""

from __future__ import annotations

import argparse

import gymnasium
import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="training budget in control periods")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("overrides", nargs="*", help="hydromj config overrides, e.g. comm=true")
    args = parser.parse_args()

    import torch
    from stable_baselines3 import SAC

    import hydromj.envs  # registers hydromj/DualRam-v0

    torch.set_num_threads(1)
    env = gymnasium.make(hydromj.envs.ENV_ID, overrides=[f"seed={args.seed}", *args.overrides])
    # Observations are forces in newtons; corrections of a few millimetres.
    model = SAC("MlpPolicy", env, seed=args.seed, learning_starts=1000, verbose=0)
    model.learn(total_timesteps=args.steps, progress_bar=False)

    obs, info = env.reset(seed=args.seed + 1)
    baseline_rms = float(env.unwrapped.core.episode.summaries()["baseline"]["rms_force_N"][0])
    forces, done = [], False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        forces.append(info["force_N"])
        done = terminated or truncated
    last = np.asarray(forces[-1000:])
    print(
        f"SAC after {args.steps} steps: rms F over the last 10 s = {np.sqrt(np.mean(last**2)):.2f} N "
        f"(P-only baseline {baseline_rms:.2f} N)"
    )


if __name__ == "__main__":
    main()
