"""The paper's six simulations (section 5): two parametrisations x three gains, Figures 5-12."""

from __future__ import annotations

import dataclasses

from ..scenario import Scenario, load_scenario

#: K_p of panels a, b, c
GAINS = (0.02, 0.05, 0.1)


@dataclasses.dataclass(frozen=True)
class PaperFigures:
    parametrisation: str  # "linear" (43) or "quadratic" (44)
    bundled: str
    trajectory: int  # figure numbers
    e_2: int
    e_3: int
    e_s: int


FIGURES = (
    PaperFigures("linear", "paper-linear", 5, 6, 7, 8),
    PaperFigures("quadratic", "paper-quadratic", 9, 10, 11, 12),
)


def paper_cases() -> list[tuple[PaperFigures, float, Scenario, str]]:
    """(figures, K_p, scenario, label) for the six cases, in figure order."""
    cases = []
    for figs in FIGURES:
        for kp in GAINS:
            scenario, label = load_scenario(figs.bundled, [f"controller.kp={kp}"])
            cases.append((figs, kp, scenario, f"{figs.bundled} with K_p = {kp:g}"))
    return cases
