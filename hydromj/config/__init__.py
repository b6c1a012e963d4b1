"""The run configuration: schema, composition, adapters and checks (``from hydromj import config``).

* :mod:`~hydromj.config.schema`: every key a user can set, typed and documented;
* :mod:`~hydromj.config.composition`: ``key=value`` overrides -> a locked, checked
  config (:func:`compose`; :func:`load` also returns the rig it built);
* :mod:`~hydromj.config.adapters`: a config -> the typed objects of the layers
  below (cylinder parameters, the rig, the SRV and admittance settings, the phases);
* :mod:`~hydromj.config.checks`: values typed right but not allowed, refused
  in one line naming the key (:class:`ConfigError`).

This facade is what the rest of the package and the tests use.
"""

from hydromj.config.adapters import (
    RIG_KINDS,
    admittance_settings,
    agent_settings,
    cylinder_names,
    learning_period,
    machine,
    n_agents,
    parameter_key,
    per_cylinder,
    profile_arguments,
    protocol,
    ram_parameters,
    reference_offsets,
    rig_description,
    rig_xml,
    shared_parameters,
    srv_settings,
    substeps,
    supply_parameters,
)
from hydromj.config.checks import validate
from hydromj.config.composition import (
    Run,
    available_rigs,
    available_studies,
    available_tasks,
    compose,
    expand_switches,
    load,
    register,
)
from hydromj.config.schema import (
    APPS,
    MAX_HIDDEN,
    MAX_RAMS,
    MAX_SUBSTEPS,
    DeployConfig,
    Leaf,
    StudyConfig,
    TrainConfig,
    schema_leaves,
)
from hydromj.errors import ConfigError

__all__ = [
    "APPS",
    "MAX_HIDDEN",
    "MAX_RAMS",
    "MAX_SUBSTEPS",
    "RIG_KINDS",
    "ConfigError",
    "DeployConfig",
    "Leaf",
    "Run",
    "StudyConfig",
    "TrainConfig",
    "admittance_settings",
    "agent_settings",
    "available_rigs",
    "available_studies",
    "available_tasks",
    "compose",
    "cylinder_names",
    "expand_switches",
    "learning_period",
    "machine",
    "load",
    "n_agents",
    "parameter_key",
    "per_cylinder",
    "profile_arguments",
    "protocol",
    "ram_parameters",
    "reference_offsets",
    "register",
    "rig_description",
    "rig_xml",
    "schema_leaves",
    "shared_parameters",
    "srv_settings",
    "substeps",
    "supply_parameters",
    "validate",
]
