"""The runs of the paper's study: which scenario files, in which group, under which label, with which outcome expected.

Every registered controller (fmu_src/control/controllers.py) has a comparison run on the paper scenario
(scenarios/paper_<key>.toml; the paper's method is scenarios/paper.toml) and a Jacobi run
(scenarios/jacobi_<key>.toml); the Gamma, paper-literal, diagnostic and theta_min runs study the paper's
method itself.
"""

from __future__ import annotations

from dataclasses import dataclass

from fmu_src.control.controllers import CONTROLLERS, PAPER_METHOD, ControllerKind

# The paper's printed values (Tables 2 and 3, docs/design.md section 5), by the paper's row names that the
# scenarios' `paper_table` gives; printed as "RMSE (rad)" but they are eq. (41)'s sigma_e and look like degrees.
PAPER_TABLE: dict[str, dict[str, float]] = {
    "suggested (adaptive + USDE)": {"roll": 1.1784, "pitch": 1.2365, "yaw": 0.0188},
    "adaptive control [35]": {"roll": 1.2838, "pitch": 1.3069, "yaw": 0.2401},
    "USDE-based control [18]": {"roll": 1.2362, "pitch": 1.2866, "yaw": 0.0906},
    "ESO-based control [36]": {"roll": 1.0877, "pitch": 1.6745, "yaw": 0.0276},
    "RBFNN-based control [37]": {"roll": 1.1871, "pitch": 1.1888, "yaw": 0.0530},
}


@dataclass(frozen=True)
class StudyRun:
    scenario: str  # file stem under the scenario folder
    group: str  # comparison | gamma | literal | jacobi | theta_min | diagnostic
    label: str  # short name in tables and figures
    expect: str  # "complete", "stop" or "either": what the lead's runs showed; a surprise is reported


def comparison_scenario(kind: ControllerKind) -> str:
    """The scenario of a controller on the paper scenario with every default."""
    return "paper" if kind is PAPER_METHOD else f"paper_{kind.key}"


def jacobi_scenario(kind: ControllerKind) -> str:
    """The same under the Jacobi master (one step of loop delay)."""
    return f"jacobi_{kind.key}"


PAPER = comparison_scenario(PAPER_METHOD)  # the paper's method on the paper scenario: the study's reference run
# The Gamma study of Fig. 11 (defaults otherwise); Gamma = 25 is the paper scenario itself.
GAMMA_RUNS = ("paper_gamma5", "paper_gamma15", PAPER)
LITERAL_RUNS = ("paper_literal_gamma5", "paper_literal_gamma15", "paper_literal")
THETA_EXACT = "paper_theta_exact"  # theta_hat held at the truth of 0-40 s
THETA_MIN_GS, THETA_MIN_JACOBI = "theta_min_m05", "jacobi_theta_min_m05"
# The one-step-delay runs: theta_min = -0.5 under both masters and the paper's method under Jacobi.
DELAY_RUNS = (THETA_MIN_GS, THETA_MIN_JACOBI, jacobi_scenario(PAPER_METHOD))

STUDY: tuple[StudyRun, ...] = (
    *(StudyRun(comparison_scenario(k), "comparison", k.study_label, "complete") for k in CONTROLLERS.values()),
    StudyRun("paper_gamma5", "gamma", "Gamma = 5", "complete"),
    StudyRun("paper_gamma15", "gamma", "Gamma = 15", "complete"),
    StudyRun("paper_literal_gamma5", "literal", "paper-literal, Gamma = 5", "either"),
    StudyRun("paper_literal_gamma15", "literal", "paper-literal, Gamma = 15", "either"),
    StudyRun("paper_literal", "literal", "paper-literal, Gamma = 25", "stop"),
    *(StudyRun(jacobi_scenario(k), "jacobi", f"{k.label}, Jacobi", "complete") for k in CONTROLLERS.values()),
    StudyRun(THETA_EXACT, "diagnostic", "adaptive + USDE, theta_hat fixed at the truth of 0-40 s", "complete"),
    StudyRun(THETA_MIN_GS, "theta_min", "theta_min = -0.5, Gauss-Seidel", "complete"),
    StudyRun(THETA_MIN_JACOBI, "theta_min", "theta_min = -0.5, Jacobi", "stop"),
)
