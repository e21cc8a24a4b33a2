"""Named parameter sets in a scenario: `[scenario] vehicle = "hummingbird"` and `imu = "icm42688p"`
(plant_models/vehicles.py: the values and their sources; docs/realistic.md).

A vehicle sets its values on every component of role plant or mixer, an IMU on every component of role imu, each
value on the components whose FMU has a parameter of that name (the mixer has no inertia); a component's own
`parameters` override the preset's. A preset no component takes is a mistake, named like any other in the file.
"""

from __future__ import annotations

from typing import Any

from plant_models.vehicles import IMUS, VEHICLES

from ..errors import ScenarioError

# scenario key -> (the presets, the roles they apply to)
PRESET_KEYS: dict[str, tuple[dict, tuple[str, ...]]] = {"vehicle": (VEHICLES, ("plant", "mixer")), "imu": (IMUS, ("imu",))}


def preset_parameters(source, vals: dict[str, Any], components: dict, variables) -> dict[str, dict[str, Any]]:
    """Component name -> the preset values it takes (before its own parameters), for the presets `vals` names;
    `variables(fmu)` gives an FMU's variables by name. ScenarioError for an unknown name or a preset nothing takes."""
    out: dict[str, dict[str, Any]] = {}
    for key, (table, roles) in PRESET_KEYS.items():
        name = vals.get(key)
        if name is None:
            continue
        if name not in table:
            raise ScenarioError(source, f"scenario.{key}", f"unknown {key} {name!r}; known: {', '.join(table)}")
        taken = False
        for comp in components.values():
            if comp.role in roles:
                params = {n: v for n, v in table[name].values.items() if n in variables(comp.fmu)}
                out.setdefault(comp.name, {}).update(params)
                taken = taken or bool(params)
        if not taken:
            raise ScenarioError(
                source, f"scenario.{key}", f"{name!r}: no component of role {' or '.join(roles)} takes its parameters"
            )
    return out
