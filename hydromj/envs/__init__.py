"""Standard RL interfaces to the rig: Gymnasium, PettingZoo, dm_env (dm_control conventions).

All three drive :class:`hydromj.envs.core.RigCore` (one physics path, one reward).
Importing this package registers the Gymnasium id ``hydromj/DualRam-v0``.
"""

from __future__ import annotations

import gymnasium

ENV_ID = "hydromj/DualRam-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="hydromj.envs.gym_env:DualRamEnv")

__all__ = ["ENV_ID"]
