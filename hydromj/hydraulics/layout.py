"""The columns of a cylinder's packed parameter row: the compiled code's view of ``CylinderParameters``.

A row is two blocks. The first, :data:`VALVE_FIELDS`, is what any actuator driven by a servovalve
shares: the supply and return ports, the metering edges and the spool, the oil, and the P loop. The
second, :data:`CYLINDER_FIELDS`, is the single-rod cylinder's own: its areas, stroke and line volume
(the chamber-volume law, ``servo.chamber_volumes``), its seal leakage and its seal friction. Within
each block the paper's Table 1 columns come first, the extended model's after them. Another kind of
actuator keeps the valve block as it is and brings its own block after it.

The compiled code names each column by its field, through :func:`column`, when its module is
imported (``servo.PS = column("supply_pressure")``, ...), so a column renamed or dropped here stops that
import with a message naming the field instead of shifting every index after it. No numba here: the
parameters' dataclasses import this module too.
"""

from __future__ import annotations

from collections.abc import Sequence

VALVE_FIELDS: tuple[str, ...] = (
    "supply_pressure",
    "return_pressure",
    "discharge_coefficient",
    "orifice_area_gradient",
    "spool_gain",
    "spool_natural_frequency",
    "spool_damping_ratio",
    "fluid_density",
    "bulk_modulus",
    "proportional_gain",
    "max_command",
    # Beyond the paper (each at its default reproduces the paper's model exactly; docs/hydraulics.md).
    "laminar_pressure",
    "spool_overlap",
    "null_bias",
    "spool_limit",
    "entrained_air",
    "air_polytropic",
    "atmospheric_pressure",
    "hose_bulk_modulus",
    "cavitation_pressure",
    "control_period",
    "dac_resolution",
)
"""The valve, oil and controller block: the first columns of every packed row."""

CYLINDER_FIELDS: tuple[str, ...] = (
    "piston_area",
    "annulus_area",
    "stroke",
    "line_volume",
    # Beyond the paper.
    "internal_leakage",
    "external_leakage",
    "coulomb_friction",
    "static_friction",
    "stribeck_velocity",
    "viscous_friction",
)
"""The single-rod cylinder's own block, after the valve block."""

PACKED_FIELDS: tuple[str, ...] = VALVE_FIELDS + CYLINDER_FIELDS
"""Column order of the packed parameter row handed to the compiled kernel."""

N_PACKED = len(PACKED_FIELDS)


def column(field: str, fields: Sequence[str] | None = None) -> int:
    """Index of ``field`` in a packed row of ``fields`` (default :data:`PACKED_FIELDS`, read at the call).

    Raises:
      ImportError: ``field`` is not one of ``fields`` (called as a module is imported, that import fails).
    """
    layout = PACKED_FIELDS if fields is None else fields
    if field not in layout:
        raise ImportError(
            f"the compiled code names the packed column {field!r}, which the layout does not have "
            f"(its columns: {', '.join(layout)})"
        )
    return list(layout).index(field)
