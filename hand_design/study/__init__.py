"""The paper study: design sweeps, normalisation, objective, search, resolution, outputs.

The three names to start from::

    from hand_design.study import StudyConfig, run_study, write_outputs

    result = run_study(StudyConfig())  # the paper's study
    write_outputs(result, "results")   # tables, summary, URDFs of the optima, report
"""

from .cache import DesignCache
from .config import ResolutionConfig, StudyConfig
from .outputs import write_figures, write_outputs
from .run import StudyResult, run_study
from .weight_cases import PAPER_CASES, WeightCase

__all__ = [
    "PAPER_CASES",
    "DesignCache",
    "ResolutionConfig",
    "StudyConfig",
    "StudyResult",
    "WeightCase",
    "run_study",
    "write_figures",
    "write_outputs",
]
