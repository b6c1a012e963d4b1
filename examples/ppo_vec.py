"""Train PPO (Stable-Baselines3) on B batched rigs of the vector env, in the fair units.

    pip install ".[examples]"
    python examples/ppo_vec.py                  # ~1 minute on a 2-core CPU (0.5 N vs P only 17.3 N)
    python examples/ppo_vec.py --steps 400000   # longer

The vector env (``gymnasium.make_vec("hydromj/DualRam-v0", num_envs=B,
vectorization_mode="vector_entry_point")``) steps B rigs in one batched episode;
``hydromj.envs.sb3_vec_env.make_sb3_vec_env`` adapts it to SB3, in the units
every deep-RL comparator uses: observations [N] / 10, an action of 1 = a 5 mm
correction, clipped at +/- 50 mm. PPO runs with SB3's defaults, its rollout of
2048 transitions split over the rigs (128 steps x 16 rigs).

An episode is what ``reset`` leaves: the P-only baseline (10 s) has run, then
4000 steps of one control period (10 ms) each, ending by truncation (SB3
bootstraps it: ``TimeLimit.truncated``). The frozen policy is then evaluated on
the native run loop (``agent=ppo init_from=...``) and its exploit force printed
beside the P-only benchmark on the same window.
"""

from __future__ import annotations

import argparse


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=120_000, help="training budget [control periods, all rigs]")
    parser.add_argument("--rigs", type=int, default=16, help="rigs stepped together (the vector env's B)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("overrides", nargs="*", help="hydromj config overrides, e.g. rig=chain rig.n_rams=3")
    args = parser.parse_args()

    import torch
    from stable_baselines3 import PPO

    from hydromj.compare.training import frozen_and_p_only, training_env

    torch.set_num_threads(1)
    overrides = ["task=sine", "comm=false", f"seed={args.seed}", *args.overrides]
    env, interface = training_env(args.rigs, overrides)
    model = PPO("MlpPolicy", env, n_steps=max(1, 2048 // args.rigs), seed=args.seed, device="cpu")
    model.learn(total_timesteps=args.steps)
    learnt, benchmark = frozen_and_p_only(model, "ppo", interface, overrides)
    print(
        f"PPO after {args.steps} control periods ({args.steps * 0.01:.0f} s of experience on {args.rigs} rigs, "
        f"{model._n_updates} epochs): exploit rms F = {learnt:.2f} N "
        f"(P only on the same window: {benchmark:.2f} N)"
    )


if __name__ == "__main__":
    main()
