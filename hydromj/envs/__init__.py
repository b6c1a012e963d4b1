"""Standard RL interfaces to the rig: Gymnasium, PettingZoo, dm_env (dm_control conventions).

All three drive :class:`hydromj.envs.core.RigCore` (one physics path, one reward).
Importing this package, as ``import hydromj`` does, registers the Gymnasium id ``hydromj/DualRam-v0``
by string entry points (nothing beyond gymnasium is imported until ``gymnasium.make``), with a
vector entry point (``gymnasium.make_vec(ENV_ID, num_envs=B, vectorization_mode="vector_entry_point")``:
B rigs in one batched episode, :mod:`hydromj.envs.vector_env`). Registered once: importing or reloading
this package again changes nothing.
"""

from __future__ import annotations

import gymnasium

ENV_ID = "hydromj/DualRam-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="hydromj.envs.gym_env:DualRamEnv",
        vector_entry_point="hydromj.envs.vector_env:DualRamVectorEnv",
    )


def _register_machines() -> tuple[str, ...]:
    """Each machine kind's own id (``hydromj/Rams-v0``, ``hydromj/TwoArms-v0``): its default machine and task,
    the ``overrides`` given to ``gymnasium.make`` added to them."""
    from hydromj.machines import kinds  # the kinds' records only: no MuJoCo, no torch

    ids = []
    for kind in kinds():
        ids.append(kind.gym_id)
        if kind.gym_id not in gymnasium.registry:
            gymnasium.register(
                id=kind.gym_id,
                entry_point="hydromj.envs.gym_env:machine_env",
                vector_entry_point="hydromj.envs.vector_env:machine_vector_env",
                kwargs={"machine": kind.name},
            )
    return tuple(ids)


MACHINE_ENV_IDS = _register_machines()
"""The machine kinds' Gymnasium ids (``hydromj/DualRam-v0``, :data:`ENV_ID`, is any machine by overrides)."""

__all__ = ["ENV_ID", "MACHINE_ENV_IDS"]
