"""The one registry of controllers: each is a control law plus zero or one estimator, and their parameters.

A control law (`ControlLaw`, the contract of laws.py's `Law`) turns the measurements and the reference into the
torque; backstepping (backstepping.py) is one law, and takes an estimator (the contract of estimator.py). A law may
take none (its controller then estimates nothing: theta_hat_* and G1_hat_* are 0, docs/architecture.md).

Everything that lists controllers reads it: the registry of every FMU (plant_models/registry.py: the controllers are its
entries of the controller role, with their variables from `ControllerKind.variables`), the FMU builder (the slave
script written from the entry), scenario validation, the metrics (which truth a controller's lumped estimate is
compared with), the study (scenario names `paper_<key>` and `jacobi_<key>`, labels, figures) and the tests.

Adding a comparator: an estimator module (or a law module), its C core, an entry here, its scenarios.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

from .adaptive import AdaptiveOnlyEstimator, AdaptiveParams
from .backstepping import BACKSTEPPING
from .cascade_pid_law import CASCADE_PID
from .eso import ESOEstimator, ESOParams
from .geometric_law import GEOMETRIC, GeometricGains
from .indi_law import INDI
from .laws import CONTROLLER_INPUTS, ControlLaw, Law, standard_outputs
from .paramspec import ParamInfo, fmu_parameters, from_flat
from .rbfnn import RBFNNEstimator, RBFParams
from .usde import AdaptiveUSDEEstimator, LumpedUSDEEstimator, USDEParams
from .varspec import PARAMETERS, Var

# What a controller estimates: the inverse-inertia parameters theta = 1/J - 1, the unknown dynamics G1
# alone (theta identified separately), or the lumped Dw = G1 + G2 with G2 = R diag(theta) tau (theta_hat = 0).
THETA, G1, DW = "theta", "G1", "Dw"


@dataclass(frozen=True)
class FreeGain:
    """The one parameter that sets how fast a controller's estimator (or, without one, its law) is, and the grid on
    which the comparison at matched robustness tunes it (the controller's default is one of its points)."""

    name: str  # an FMU parameter of one of the controller's groups
    grid: tuple[float, ...]  # ascending, positive


@dataclass(frozen=True)
class ControllerKind:
    """One controller of the registry: its law, its estimator (or none), their parameters, its names and citation.

    The rules every entry keeps (checked here, each named in its error): an entry has an estimator (`make`) exactly
    when its law takes one; it estimates something (`estimates`) exactly when it has an estimator; it estimates at
    most one lumped term (G1 or Dw); its free gain is a parameter of its groups, with a grid that holds its default."""

    model_name: str  # FMU model name
    key: str  # short name in scenario, figure and report names (paper_<key>.toml, jacobi_<key>.toml)
    label: str  # short name in tables and figures
    estimator: str  # the estimator's name in running text ("" without one)
    title: str
    reference: str  # the paper's citation of the method
    description: str
    lumped_meaning: str  # what G1_hat_* carries for this controller ("zero ..." without a lumped estimate)
    estimates: tuple[str, ...]  # THETA, G1, DW: what its estimator estimates (() without one)
    groups: tuple[type, ...]  # estimator parameter dataclasses, in constructor order (() without one)
    make: Callable[..., Any] | None  # the estimator from its groups (None: the law takes none)
    free_gain: FreeGain  # what the comparison at matched robustness tunes
    paper_figures: str = ""  # the paper's figure numbers of this controller's runs ("12-13"), if any
    law: ControlLaw = BACKSTEPPING

    def __post_init__(self) -> None:
        name = self.model_name
        if (self.make is not None) != self.law.takes_estimator:
            takes = "takes an estimator" if self.law.takes_estimator else "takes no estimator"
            raise ValueError(
                f"{name}: its law {self.law.name} {takes}: give `make` {'an estimator' if self.law.takes_estimator else 'None'}"
            )
        if bool(self.estimates) != (self.make is not None):
            raise ValueError(f"{name}: a controller estimates something (`estimates`) exactly when it has an estimator")
        if not set(self.estimates) <= {THETA, G1, DW} or {G1, DW} <= set(self.estimates):
            raise ValueError(
                f"{name}: estimates {self.estimates} must be among {THETA}, {G1}, {DW}, with at most one lumped term"
            )
        g = self.free_gain
        default = self.default(g.name)  # KeyError naming the parameter when no group has it
        if list(g.grid) != sorted(set(g.grid)) or not all(v > 0 for v in g.grid) or default not in g.grid:
            raise ValueError(
                f"{name}: the free gain {g.name}'s grid {g.grid} must be ascending, positive and hold its default {default}"
            )

    def default(self, name: str) -> float:
        """The default of one of the controller's parameters (KeyError naming it when no group has it)."""
        for group in self.parameter_groups:
            for f in fields(group):
                if f.name == name:
                    return float(f.default)
        raise KeyError(f"{self.model_name} has no parameter {name!r}")

    @property
    def estimates_theta(self) -> bool:
        """Whether theta_hat_* is an estimate (else it is 0)."""
        return THETA in self.estimates

    @property
    def lumped_truth(self) -> str | None:
        """The truth G1_hat_* is compared with: G1 (the plant's G1_true), DW (G1_true + G2_true) or None (no estimate)."""
        return G1 if G1 in self.estimates else DW if DW in self.estimates else None

    @property
    def fmu_description(self) -> str:
        """The FMU's description attribute."""
        return f"{self.title} {self.reference}: {self.description}"

    @property
    def study_label(self) -> str:
        """The label of its run in the comparison of the study, with the citation."""
        return f"{self.label} {self.reference}"

    @property
    def parameter_groups(self) -> tuple[type, ...]:
        """Every parameter dataclass of the controller in FMU order: the law's, the estimator's, then the law's `after`
        groups (backstepping's: which torque the estimator is fed, last so that adding it kept every other value
        reference)."""
        return (*self.law.groups, *self.groups, *self.law.after)

    @property
    def variables(self) -> tuple[Var | object, ...]:
        """The FMU's variables in value-reference order (laws.py): the standard inputs and outputs, the law's own
        outputs, the parameters, the law's own inputs."""
        return (*CONTROLLER_INPUTS, *standard_outputs(self.lumped_meaning), *self.law.outputs, PARAMETERS, *self.law.inputs)

    @property
    def core_modules(self) -> tuple[str, ...]:
        """The modules whose docstrings state its equations: the law's, then the estimator's and its groups'."""
        mods = [self.law.module]
        for obj in (*([self.make] if self.make else []), *self.groups):
            if obj.__module__ not in mods:
                mods.append(obj.__module__)
        return tuple(mods)

    def parameters(self) -> list[ParamInfo]:
        """Every FMU parameter of the controller, in FMU order."""
        return [p for g in self.parameter_groups for p in fmu_parameters(g)]

    def build(self, values: dict[str, float] | None = None) -> Law:
        """A controller from flat parameter values (FMU parameter names); defaults where absent. The estimator's groups
        are validated first, then the estimator is built, then the law (which validates its own groups)."""
        values = values or {}
        law = self.law
        mine = [from_flat(g, values) for g in (*law.groups, *law.after)]
        if self.make is None:
            return law.make(*mine)
        groups = [from_flat(g, values) for g in self.groups]
        for g in groups:
            g.validate()
        return law.make(*mine, estimator=self.make(*groups))

    def retune(self, ctrl: Law, values: dict[str, float]) -> None:
        """New values of the tunable groups (the law's, then the estimator's), each validated before any is taken."""
        mine = [from_flat(g, values) for g in self.law.groups]
        groups = [from_flat(g, values) for g in self.groups]
        for g in (*mine, *groups):
            g.validate()
        ctrl.retune(*mine)
        if ctrl.estimator is not None:
            ctrl.estimator.retune(*groups)


CONTROLLERS: dict[str, ControllerKind] = {
    k.model_name: k
    for k in (
        ControllerKind(
            "AdaptiveUSDEController",
            "adaptive_usde",
            "adaptive + USDE",
            "USDE plus the adaptive law",
            "Adaptive control with USDE",
            "(the paper's method)",
            "Backstepping (25), (29) with the USDE (16) for G1 and the adaptive law (5) for theta = 1/J - 1.",
            "G1_hat, the USDE estimate of G1 (eq. (16))",
            (THETA, G1),
            (USDEParams, AdaptiveParams),
            AdaptiveUSDEEstimator,
            FreeGain("k", (0.0025, 0.005, 0.01, 0.02, 0.04)),
            "3-10",
        ),
        ControllerKind(
            "AdaptiveController",
            "adaptive",
            "adaptive only",
            "adaptive law",
            "Adaptive control",
            "[35]",
            "Backstepping (25), (29) with the adaptive law (5) only: G1_hat = 0.",
            "zero (no disturbance estimate)",
            (THETA,),
            (AdaptiveParams,),
            AdaptiveOnlyEstimator,
            FreeGain("Gamma", (5.0, 25.0, 100.0)),
            "12-13",
        ),
        ControllerKind(
            "USDEController",
            "usde",
            "USDE only",
            "USDE",
            "USDE-based control",
            "[18]",
            "Backstepping (25), (29) with a lumped USDE (42) for Dw = G1 + G2; theta_hat = 0.",
            "Dw_hat, the lumped USDE estimate of G1 + G2 (eq. (42))",
            (DW,),
            (USDEParams,),
            LumpedUSDEEstimator,
            FreeGain("k", (0.0025, 0.005, 0.01, 0.02, 0.04)),
            "14-15",
        ),
        ControllerKind(
            "ESOController",
            "eso",
            "ESO",
            "ESO",
            "ESO-based control",
            "[36]",
            "Backstepping (25), (29) with a second-order linear ESO (43) for Dw = G1 + G2; theta_hat = 0.",
            "Dw_hat, the ESO estimate of G1 + G2 (eq. (43))",
            (DW,),
            (ESOParams,),
            ESOEstimator,
            FreeGain("omega0", (50.0, 100.0, 200.0, 400.0, 800.0)),
        ),
        ControllerKind(
            "RBFNNController",
            "rbfnn",
            "RBFNN",
            "RBFNN",
            "RBFNN-based control",
            "[37]",
            "Backstepping (25), (29) with an RBF network (44)-(45) for Dw = G1 + G2; theta_hat = 0.",
            "Dw_hat, the RBF-network estimate of G1 + G2 (eq. (44))",
            (DW,),
            (RBFParams,),
            RBFNNEstimator,
            FreeGain("Gamma_w", (2.5, 10.0, 40.0, 160.0)),
        ),
        # The controllers that fly (docs/flying.md): laws of their own, no estimator.
        ControllerKind(
            "CascadePIDController",
            "cascade_pid",
            "PX4 cascade",
            "",
            "Cascaded attitude P and rate PID",
            "(PX4 mc_att_control + mc_rate_control; Brescianini et al. 2013)",
            "PX4's quaternion attitude P with reduced yaw weight, rate limits, rate PID with the derivative on the "
            "measurement through a D-term low-pass, anti-windup and integrator limits, feed-forward; PX4 v1.13.3 "
            "defaults on the normalised torque, scaled by the vehicle's torque authority.",
            "zero (no disturbance estimate)",
            (),
            (),
            None,
            FreeGain("rate_p_scale", (0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0)),
            law=CASCADE_PID,
        ),
        ControllerKind(
            "INDIController",
            "indi",
            "INDI",
            "",
            "Incremental nonlinear dynamic inversion",
            "(Smeur, Chu and de Croon, JGCD 2016)",
            "The torque increment J_hat (nu - alpha_f) on the filtered actuator feedback, with the same Butterworth "
            "filter on the rate and the torque; Paparazzi's Bebop INDI gains, the reference's feed-forward.",
            "zero (no disturbance estimate)",
            (),
            (),
            None,
            FreeGain("filt_cutoff", (2.0, 4.0, 8.0, 16.0, 32.0)),
            law=INDI,
        ),
        ControllerKind(
            "GeometricController",
            "geometric",
            "geometric SO(3)",
            "",
            "Geometric tracking control on SO(3)",
            "(Lee, Leok and McClamroch, CDC 2010)",
            "M = -k_R e_R - k_Omega e_Omega + Omega x J Omega - J (hat(Omega) R^T R_d Omega_d - R^T R_d dOmega_d) "
            "with the reference's feed-forward; Lee et al.'s gains scaled by the inertia.",
            "zero (no disturbance estimate)",
            (),
            (),
            None,
            FreeGain("k_R", tuple(GeometricGains().k_R * f for f in (0.25, 0.5, 1.0, 2.0, 4.0, 8.0))),
            law=GEOMETRIC,
        ),
    )
}

# The method the paper proposes; the other entries are its comparators.
PAPER_METHOD: ControllerKind = CONTROLLERS["AdaptiveUSDEController"]


def by_key(key: str) -> ControllerKind:
    """The registered controller with this short key."""
    for kind in CONTROLLERS.values():
        if kind.key == key:
            return kind
    raise KeyError(f"no controller with key {key!r}; keys: {', '.join(k.key for k in CONTROLLERS.values())}")
