"""Control periods per second of the vectorised RL interface, against Gymnasium's SyncVectorEnv.

Measured in one run, random actions of a few millimetres, the episode's
correction phases (the P-only baseline that ``reset`` runs is not counted):

* **vector**: ``gymnasium.make_vec("hydromj/DualRam-v0", num_envs=B,
  vectorization_mode="vector_entry_point")``: B rigs in one batched Episode
  (one MuJoCo model per physics shard, one numba loop per shard; shards run in
  parallel threads, one per core);
* **vector, 1 thread**: the same with ``threads=1``;
* **sync**: ``gymnasium.make_vec(..., vectorization_mode="sync")``: B separate
  single-rig envs stepped one after another (Gymnasium's ``SyncVectorEnv``).

Every env runs the paper's sine task with a 1 s baseline (``reset`` is not
timed). Steps are timed after a warm-up (JIT compilation and model build excluded);
``--steps`` vector steps each (the sync env, ~50x slower, for
``--sync-steps``). Rates are B x steps / wall time.

    python benchmarks/bench_vecenv.py                 # B = 256
    python benchmarks/bench_vecenv.py --rigs 64 256 --steps 300
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

SHORT_BASELINE = ["task.baseline_s=1"]
"""A 1 s P-only baseline in ``reset`` (it is not timed; the steps cost the same)."""


def rate(env, n_envs: int, steps: int, seed: int = 0) -> float:
    """Control periods per second of ``env`` over ``steps`` steps (after 10 warm-up steps)."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    actions = rng.uniform(-2e-3, 2e-3, size=(steps + 10, n_envs, env.single_action_space.shape[0]))
    for k in range(10):
        env.step(actions[k])
    start = time.perf_counter()
    for k in range(10, steps + 10):
        env.step(actions[k])
    return n_envs * steps / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> int:
    import gymnasium

    import hydromj.envs  # noqa: F401 - registers the ids

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rigs", type=int, nargs="+", default=[256])
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--sync-steps", type=int, default=20)
    args = parser.parse_args(argv)
    print(f"{os.cpu_count()} cores; rates in control periods per second")
    print(f"{'B':>5} {'vector':>10} {'vector 1 thread':>16} {'sync':>9} {'vector/sync':>12}")
    for b in args.rigs:
        vector = gymnasium.make_vec(
            hydromj.envs.ENV_ID, num_envs=b, vectorization_mode="vector_entry_point", overrides=SHORT_BASELINE
        )
        fast = rate(vector, b, args.steps)
        single = gymnasium.make_vec(
            hydromj.envs.ENV_ID,
            num_envs=b,
            vectorization_mode="vector_entry_point",
            overrides=SHORT_BASELINE,
            threads=1,
        )
        one_thread = rate(single, b, args.steps)
        sync = gymnasium.make_vec(hydromj.envs.ENV_ID, num_envs=b, vectorization_mode="sync", overrides=SHORT_BASELINE)
        slow = rate(sync, b, args.sync_steps)
        print(f"{b:5d} {fast:10.0f} {one_thread:16.0f} {slow:9.0f} {fast / slow:11.1f}x", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
