"""The paper in one place (Mazur, Płaskonka, Kaczmarek 2015, section 5): its six cases, its
claims (one definition, read by the report and the tests), Figures 5-12 and the two past it,
report.md, and `reproduce`, which the command line calls."""

from .. import _jax  # noqa: F401  (JAX with 64-bit floats, before any module of this layer)
from ._cases import FIGURES, GAINS, PaperFigures, paper_cases
from ._claims import (
    CLAIMS,
    FLOOR,
    Claim,
    Run,
    claims,
    errors_vanish,
    larger_gain_faster,
    normal_errors_positive,
    paper_matrix_regular,
    s_reaches_s_d,
)
from ._figures import erratum_figure, error_figure, singularity_figure, trajectory_figure
from ._index import view_name, write_index
from ._report import write_report
from ._reproduce import beyond_figures, reproduce

__all__ = [
    "CLAIMS",
    "FIGURES",
    "FLOOR",
    "GAINS",
    "Claim",
    "PaperFigures",
    "Run",
    "beyond_figures",
    "claims",
    "errors_vanish",
    "larger_gain_faster",
    "normal_errors_positive",
    "paper_matrix_regular",
    "s_reaches_s_d",
    "erratum_figure",
    "error_figure",
    "paper_cases",
    "reproduce",
    "singularity_figure",
    "trajectory_figure",
    "view_name",
    "write_index",
    "write_report",
]
