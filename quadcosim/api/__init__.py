"""The public Python API of quadcosim, also importable from `quadcosim` itself (docs/api.md):

    import quadcosim as qc

    sc = qc.load("paper", stop=10.0)                        # a scenario file, checked
    res = qc.run(sc.with_parameters({"controller.Gamma": 5.0}))
    res["plant.roll"], res.metrics, res.rmse_deg("2-10"), res.plot()

Scenarios: `load`, `scenario` (built in code), `grid`, `controllers`, `fmu_path`; running: `run`, `run_many`
(locally or on Dask), `sweep`, `reproduce`, `export_ssp`, `compare`, `robustness`; results: `Result`, `SweepResult`.
The names listed in `__all__` are the stable interface.
"""

from __future__ import annotations

# Re-exported: __all__ below is quadcosim.API, which a linter cannot read, hence the noqa.
from .. import API
from ..cosim.scenario import Scenario  # noqa: F401
from ..errors import InitializationError, ScenarioError, SimulationError, UsageError  # noqa: F401
from .result import Result  # noqa: F401
from .running import SweepResult, compare, export_ssp, reproduce, robustness, run, run_many, sweep  # noqa: F401
from .scenarios import controllers, fmu_path, grid, load, scenario  # noqa: F401

# The stable names, listed once, in quadcosim/__init__.py (which loads this package on the first use of one).
__all__ = list(API)
