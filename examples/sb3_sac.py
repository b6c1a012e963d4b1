"""Train a standard deep-RL agent (Stable-Baselines3 SAC) on the paper's rig, in the fair units.

    pip install ".[examples]"
    python examples/sb3_sac.py                 # ~2 minutes on a 2-core CPU (2.4 N vs P only 17.3 N)
    python examples/sb3_sac.py --steps 32000   # longer

One central policy chooses both rams' corrections from their force histories,
trained through the SB3 ``VecEnv`` of the vector env (``hydromj.envs.sb3_vec_env``)
in the units every deep-RL comparator uses (``hydromj.compare.cases``):
observations are forces [N] / 10; an action of 1 is a 5 mm correction, clipped
at +/- 50 mm (``PolicyUnits``, saved beside the policy as ``.units.json``). SAC
runs as its authors set it up, with one gradient step per transition.

An episode is what ``reset`` leaves: the task's P-only baseline (10 s) has run,
then each step is one control period (10 ms) of the learning and exploit phases,
4000 steps, ending by truncation. After training, the policy is frozen and
evaluated on the native run loop (``agent=sac init_from=...``) as the comparison
evaluates it, and its exploit force is printed beside the P-only benchmark on
the same window.
"""

from __future__ import annotations

import argparse


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=8000, help="training budget [control periods, all rigs]")
    parser.add_argument("--rigs", type=int, default=4, help="rigs stepped together while training")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("overrides", nargs="*", help="hydromj config overrides, e.g. task.learn_s=10")
    args = parser.parse_args()

    import torch
    from stable_baselines3 import SAC

    from hydromj.compare.training import frozen_and_p_only, training_env

    torch.set_num_threads(1)
    overrides = ["task=sine", "comm=false", f"seed={args.seed}", *args.overrides]
    env, interface = training_env(args.rigs, overrides)
    model = SAC("MlpPolicy", env, train_freq=1, gradient_steps=-1, seed=args.seed, device="cpu")
    model.learn(total_timesteps=args.steps)
    learnt, benchmark = frozen_and_p_only(model, "sac", interface, overrides)
    print(
        f"SAC after {args.steps} control periods ({args.steps * 0.01:.0f} s of experience on {args.rigs} rigs, "
        f"{model._n_updates} gradient steps): exploit rms F = {learnt:.2f} N "
        f"(P only on the same window: {benchmark:.2f} N)"
    )


if __name__ == "__main__":
    main()
