"""The paper study: design sweeps, normalisation, objective, search, resolution, outputs."""

from .config import PAPER_CASES, ResolutionConfig, StudyConfig, WeightCase

__all__ = ["PAPER_CASES", "ResolutionConfig", "StudyConfig", "WeightCase"]
