"""Training the deep-RL comparators as their authors set them up, on the case's own task.

* ``ppo`` and ``sac``: Stable-Baselines3, one central policy (every ram's
  forces in, every ram's correction out) through the Gymnasium vector env
  (:data:`~hydromj.compare.cases.RL_ENVS` rigs), with SB3's documented default
  hyper-parameters; the one change is PPO's rollout length per env, 128, so
  that a rollout holds 2048 transitions as SB3's default (2048 steps x 1 env),
  and SAC's one gradient step per transition (``train_freq=1,
  gradient_steps=-1``: one vector step of 16 rigs gives 16 updates).
* ``ippo`` and ``ippo_comm``: :func:`hydromj.compare.ippo.train_ippo`.

Every policy acts through the same :class:`~hydromj.agents.observation.PolicyUnits`
(observations / 10, actions of 5 mm clipped at +/- 50 mm), saved with it, and
is saved at fractions of its budget for the learning curves.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hydromj.agents.observation import PolicyUnits
from hydromj.compare.cases import ACTION_LIMIT_M, ACTION_UNIT_M, FORCE_UNIT_N, RL_ENVS, Case, method_agent
from hydromj.compare.ippo import train_ippo

SB3_SETTINGS: dict[str, dict[str, Any]] = {
    "PPO": {"n_steps": 2048 // RL_ENVS},
    "SAC": {"train_freq": 1, "gradient_steps": -1},
}
"""What differs from SB3's defaults (``learning_rate``, ``batch_size``, ``gamma``, networks ... are SB3's own), by
Stable-Baselines3 algorithm class."""


def units(n_obs: int) -> PolicyUnits:
    """The one interface every deep-RL policy trains and is evaluated through."""
    return PolicyUnits(np.full(n_obs, FORCE_UNIT_N), ACTION_UNIT_M, ACTION_LIMIT_M)


def training_env(n_rigs: int, overrides: Sequence[str], threads: int | None = 1):
    """An SB3 ``VecEnv`` of ``n_rigs`` rigs of the run ``overrides`` in the comparison's units, and those units."""
    from hydromj.envs.sb3_vec_env import make_sb3_vec_env  # start-up: stable-baselines3 only for deep-RL training

    interface = units(make_sb3_vec_env(1, overrides).observation_space.shape[0])
    return make_sb3_vec_env(n_rigs, overrides, units=interface, threads=threads), interface


def save_sb3(model, interface: PolicyUnits, path: str | Path) -> str:
    """Save an SB3 model at ``path`` with its units beside it (``<path>.units.json``); returns the path."""
    from hydromj.agents.policy import units_path

    model.save(str(path))
    interface.save(units_path(path))
    return str(path)


def frozen_and_p_only(
    model, algorithm: str, interface: PolicyUnits, overrides: Sequence[str], trials: int = 4
) -> tuple[float, float]:
    """Median exploit rms of the object's internal force [N]: the frozen ``model`` and P only, same rig and window.

    The policy is evaluated as in the comparison (:func:`hydromj.compare.evaluation.evaluate`: the native run
    loop, ``agent=<algorithm> init_from=...``, evaluation seed 0) on ``trials`` trials; P only on the same.
    """
    import tempfile

    from hydromj.compare.evaluation import evaluate

    case = Case("custom", "-", "-", tuple(overrides))
    with tempfile.TemporaryDirectory() as tmp:
        path = save_sb3(model, interface, Path(tmp) / f"{algorithm}.zip")
        learnt = float(np.median(evaluate(algorithm, case, trials, policy=path)["rms"]))
    return learnt, float(np.median(evaluate("p_only", case, trials)["rms"]))


def checkpoint_path(path: str | Path, steps: int) -> Path:
    """Where the policy saved after ``steps`` control periods of its budget goes (beside the final one)."""
    p = Path(path)
    return p.with_name(f"{p.stem}.at{steps}{p.suffix}")


def train_policy(
    algorithm: str, case: Case, seed: int, steps: int, path: str, checkpoints: tuple[float, ...] = (1.0,)
) -> dict[str, Any]:
    """Train one policy of ``algorithm`` on ``case`` with training seed ``seed`` for ``steps`` control periods.

    The final policy goes to ``path`` (``.zip`` for SB3 with its ``.units.json``, ``.pt`` for IPPO); a
    checkpoint at fraction f of the budget beside it (:func:`checkpoint_path`).

    Returns:
      ``{"wall_s", "steps", "updates", "checkpoints": [(steps, path), ...]}``; ``steps`` counts control
      periods of every rig together (the experience, in simulated seconds, is steps x the period).
    """
    torch.set_num_threads(1)
    spec, comm = method_agent(algorithm)
    if spec.compared == "independent":
        return train_ippo(
            [*case.overrides, f"comm={'true' if comm else 'false'}"],
            seed=seed,
            steps=steps,
            path=path,
            make_units=units,
            checkpoints=checkpoints,
        )
    return _train_sb3(algorithm, case, seed, steps, path, checkpoints)


def _train_sb3(
    algorithm: str, case: Case, seed: int, steps: int, path: str, checkpoints: tuple[float, ...]
) -> dict[str, Any]:
    import stable_baselines3  # start-up: stable-baselines3 (optional) only for deep-RL policies
    from stable_baselines3.common.callbacks import BaseCallback  # start-up: as above

    env, interface = training_env(RL_ENVS, [*case.overrides, "comm=false", f"seed={seed}"])
    cls = getattr(stable_baselines3, algorithm.upper())
    model = cls("MlpPolicy", env, seed=seed, device="cpu", **SB3_SETTINGS.get(cls.__name__, {}))
    marks = sorted({max(RL_ENVS, int(round(f * steps))) for f in checkpoints})
    saved: list[tuple[int, str]] = []

    class Checkpoints(BaseCallback):
        def _on_step(self) -> bool:
            while marks and self.num_timesteps >= marks[0] and marks[0] < steps:
                target = save_sb3(self.model, interface, checkpoint_path(path, marks.pop(0)))
                saved.append((int(self.num_timesteps), target))
            return True

    start = time.perf_counter()
    model.learn(total_timesteps=steps, callback=Checkpoints())
    saved.append((int(model.num_timesteps), save_sb3(model, interface, path)))
    # Gradient steps: SAC counts them; PPO counts epochs, each of rollout / batch_size minibatches.
    on_policy = isinstance(model, stable_baselines3.PPO)
    updates = int(model._n_updates) * (model.n_steps * RL_ENVS // model.batch_size if on_policy else 1)
    return {
        "wall_s": time.perf_counter() - start,
        "steps": int(model.num_timesteps),
        "updates": updates,
        "checkpoints": saved,
    }
