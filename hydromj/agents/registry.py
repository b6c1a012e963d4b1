"""Agents by name (``agent=NAME`` on the command line), as ``mujoco_playground``'s ``registry.load``.

from hydromj.agents import registry
agent = registry.load("oracle", context)      # an unknown name: ValueError listing the names
registry.register(AgentSpec("mine", MyAgent))  # or register("mine", MyAgent, learns_online=True, ...)
registry.get_spec("srv").learns_online        # what an agent can do: its AgentSpec

The registry and the specs live in :mod:`hydromj.agents.spec`; this module is their name on the path users
already type.
"""

from __future__ import annotations

from hydromj.agents.spec import AgentSpec, get_spec, load, names, register, specs

__all__ = ["AgentSpec", "get_spec", "load", "names", "register", "specs"]
