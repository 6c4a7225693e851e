"""Small manifests for replicate tests: every number explicit, scenes of a few hundred grains."""
from __future__ import annotations

import copy
from typing import Any

#: Barrier sensor heights of the test manifests, m (as the example campaign's).
SENSOR_HEIGHTS_M = (0.015, 0.045, 0.075, 0.105)

#: Everything frictionless: grains at rest behave like a fluid (K = 1).
FRICTIONLESS = {"friction": 0.0, "bed_friction": 0.0, "wall_friction": 0.0, "barrier_friction": 0.0}


def manifest(*, inclination_deg: float = 25.0, width_m: float = 0.05, barrier_x_m: float = 0.4,
             barrier: str = "check", slit_width_m: float = 0.0, n_slits: int = 0,
             d_max_m: float = 0.01, fluid_density_kg_m3: float = 0.0,
             dem: dict[str, Any] | None = None, basal_x_m: float | None = None) -> dict[str, Any]:
    """A merged run manifest (README, input contract) with four barrier sensors and a basal plate."""
    barrier_table: dict[str, Any] = {"type": barrier, "x_m": barrier_x_m, "height_m": 0.3}
    if barrier == "slit":
        barrier_table.update(slit_width_m=slit_width_m, n_slits=n_slits)
    sensors = [{"name": f"P{i + 1}", "kind": "barrier_pressure", "log": "daq", "channel": f"P{i + 1}",
                "unit": "Pa", "height_m": h} for i, h in enumerate(SENSOR_HEIGHTS_M)]
    sensors.append({"name": "N1", "kind": "basal_normal", "log": "daq", "channel": "N1", "unit": "Pa",
                    "x_m": barrier_x_m - 0.15 if basal_x_m is None else basal_x_m})
    return {
        "schema": "flume-run/1", "run_id": "T1",
        "flume": {"inclination_deg": inclination_deg, "width_m": width_m},
        "material": {"solid_fraction": 0.6, "solid_density_kg_m3": 2650.0,
                     "fluid_density_kg_m3": fluid_density_kg_m3, "d_max_m": d_max_m},
        "barrier": barrier_table,
        "logs": [{"name": "daq", "file": "daq.csv"}],
        "sensors": sensors,
        # the release scene unless the test asks for the inflow (the rules here are the release's)
        "dem": {"approach": "release", **copy.deepcopy(dem or {})},
    }
