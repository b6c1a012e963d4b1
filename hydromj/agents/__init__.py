"""The agents: what corrects each actuator's reference, by name (``agent=NAME``).

``get_spec(name)`` answers what an agent is and can do (:class:`AgentSpec`); ``register`` adds one in this
process, the entry-point group ``hydromj.agents`` from a distribution. Importing this package imports no
agent's own module (torch, Stable-Baselines3): each is imported when it is built.
"""

from hydromj.agents.spec import AgentSpec, get_spec, names, register, specs

__all__ = ["AgentSpec", "get_spec", "names", "register", "specs"]
