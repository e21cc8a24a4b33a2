"""The one list of controllers: each is the backstepping core plus one estimator and its parameters.

Adding a comparator: an estimator module, an entry here, a slave script (three lines), a scenario.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .adaptive import AdaptiveOnlyEstimator, AdaptiveParams
from .backstepping import BacksteppingController, BacksteppingGains
from .eso import ESOEstimator, ESOParams
from .paramspec import ParamInfo, fmu_parameters, from_flat
from .rbfnn import RBFNNEstimator, RBFParams
from .usde import AdaptiveUSDEEstimator, LumpedUSDEEstimator, USDEParams


@dataclass(frozen=True)
class ControllerKind:
    model_name: str
    title: str
    reference: str
    description: str
    lumped_meaning: str  # what G1_hat_* carries for this controller
    groups: tuple[type, ...]  # estimator parameter dataclasses, in constructor order
    make: Callable[..., Any]

    def parameters(self) -> list[ParamInfo]:
        out = fmu_parameters(BacksteppingGains)
        for g in self.groups:
            out += fmu_parameters(g)
        return out

    def split(self, values: dict[str, float]) -> tuple[BacksteppingGains, list[Any]]:
        return from_flat(BacksteppingGains, values), [from_flat(g, values) for g in self.groups]

    def build(self, values: dict[str, float] | None = None) -> BacksteppingController:
        """A controller from flat parameter values (FMU parameter names); defaults where absent."""
        gains, groups = self.split(values or {})
        for g in groups:
            g.validate()
        return BacksteppingController(gains, self.make(*groups))

    def retune(self, ctrl: BacksteppingController, values: dict[str, float]) -> None:
        gains, groups = self.split(values)
        gains.validate()
        for g in groups:
            g.validate()
        ctrl.retune(gains)
        ctrl.estimator.retune(*groups)


CONTROLLERS: dict[str, ControllerKind] = {
    k.model_name: k
    for k in (
        ControllerKind(
            "AdaptiveUSDEController",
            "Adaptive control with USDE",
            "(the paper's method)",
            "Backstepping (25), (29) with the USDE (16) for G1 and the adaptive law (5) for theta = 1/J - 1.",
            "G1_hat, the USDE estimate of G1 (eq. (16))",
            (USDEParams, AdaptiveParams),
            AdaptiveUSDEEstimator,
        ),
        ControllerKind(
            "AdaptiveController",
            "Adaptive control",
            "[35]",
            "Backstepping (25), (29) with the adaptive law (5) only: G1_hat = 0.",
            "zero (no disturbance estimate)",
            (AdaptiveParams,),
            AdaptiveOnlyEstimator,
        ),
        ControllerKind(
            "USDEController",
            "USDE-based control",
            "[18]",
            "Backstepping (25), (29) with a lumped USDE (42) for Dw = G1 + G2; theta_hat = 0.",
            "Dw_hat, the lumped USDE estimate of G1 + G2 (eq. (42))",
            (USDEParams,),
            LumpedUSDEEstimator,
        ),
        ControllerKind(
            "ESOController",
            "ESO-based control",
            "[36]",
            "Backstepping (25), (29) with a second-order linear ESO (43) for Dw = G1 + G2; theta_hat = 0.",
            "Dw_hat, the ESO estimate of G1 + G2 (eq. (43))",
            (ESOParams,),
            ESOEstimator,
        ),
        ControllerKind(
            "RBFNNController",
            "RBFNN-based control",
            "[37]",
            "Backstepping (25), (29) with an RBF network (44)-(45) for Dw = G1 + G2; theta_hat = 0.",
            "Dw_hat, the RBF-network estimate of G1 + G2 (eq. (44))",
            (RBFParams,),
            RBFNNEstimator,
        ),
    )
}
