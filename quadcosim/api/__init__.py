"""The public Python API of quadcosim, also importable from `quadcosim` itself (docs/api.md):

    import quadcosim as qc

    sc = qc.load("paper", stop=10.0)                        # a scenario file, checked
    res = qc.run(sc.with_parameters({"controller.Gamma": 5.0}))
    res["plant.roll"], res.metrics, res.rmse_deg("2-10"), res.plot()

Scenarios: `load`, `scenario` (built in code), `grid`, `controllers`, `fmu_path`; running: `run`, `run_many`
(locally or on Dask), `sweep`, `reproduce`, `export_ssp`; results: `Result`, `SweepResult`. The names listed
in `__all__` are the stable interface.
"""

from __future__ import annotations

from ..cosim.scenario import Scenario
from ..errors import InitializationError, ScenarioError, SimulationError, UsageError
from .result import Result
from .running import SweepResult, export_ssp, reproduce, run, run_many, sweep
from .scenarios import controllers, fmu_path, grid, load, scenario

__all__ = [
    "Scenario",
    "Result",
    "SweepResult",
    "load",
    "scenario",
    "grid",
    "controllers",
    "fmu_path",
    "run",
    "run_many",
    "sweep",
    "reproduce",
    "export_ssp",
    "ScenarioError",
    "SimulationError",
    "InitializationError",
    "UsageError",
]
