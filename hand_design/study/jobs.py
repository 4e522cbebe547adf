"""A design job: one chain design (a thumb, four fingers sharing lengths, or one finger), its URDF and cache key."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .. import __version__
from ..engines import default_engine
from ..exceptions import InvalidParameterError, UnknownNameError
from ..hand_parameters import HandParameters
from ..metrics import ChainMetrics, evaluate_chain
from ..model import HandModel
from ..params import FINGER_NAMES
from ..sampling import Sampling
from ..urdf import cached_urdf, find_cached_urdf, store_cached_urdf
from .cache import content_key

#: Settings in a job's cache key only when they differ from their defaults (so older keys stay valid).
_OPTIONAL = ("linear_step", "fit_step", "collisions")
#: Kinds of a :class:`DesignJob`: the thumb, the four fingers together, or one finger.
JOB_KINDS: tuple[str, ...] = ("thumb", "finger", *FINGER_NAMES)


@dataclass(frozen=True)
class DesignJob:
    """One chain design to evaluate.

    Attributes:
        kind: ``"thumb"``, ``"finger"`` (the four fingers, sharing ``lengths``), or a finger name (that finger
            alone, whose parameters ``hand`` holds already); else UnknownNameError.
        lengths: The design's three lengths (for one finger, ``hand.lengths_of(kind)``).
        hand: The hand's other parameters (its lengths of the other kind are kept); a one-finger job's ``lengths``
            must be its hand's lengths of that finger (InvalidParameterError).

    """

    kind: str
    lengths: tuple[float, ...]
    hand: HandParameters
    settings: Sampling = field(hash=False)  # its steps are a dict

    def __post_init__(self) -> None:
        if self.kind not in JOB_KINDS:
            raise UnknownNameError("design kind", self.kind, JOB_KINDS)
        if self.kind in FINGER_NAMES and tuple(self.lengths) != self.hand.lengths_of(self.kind):
            raise InvalidParameterError(
                f"a {self.kind} design's lengths {tuple(self.lengths)} must be its hand's "
                f"{self.hand.lengths_of(self.kind)}",
                name=self.kind,
                value=tuple(self.lengths),
            )

    @property
    def chains(self) -> tuple[str, ...]:
        """The chains evaluated for this design."""
        return FINGER_NAMES if self.kind == "finger" else (self.kind,)

    def params(self) -> HandParameters:
        """Hand parameters with this design's lengths (a one-finger job's hand as it is)."""
        if self.kind in FINGER_NAMES:
            return self.hand
        return self.hand.with_lengths(**{self.kind: self.lengths})

    def _urdf_args(self) -> dict[str, Any]:
        """The chains of this job's URDF (:func:`~hand_design.urdf.generate_urdf`), kinematics only."""
        fingers = {"thumb": False, "finger": True}.get(self.kind, self.chains)
        return {"thumb": self.kind == "thumb", "fingers": fingers, "visuals": False}

    def urdf(self, urdf_dir: str | None, *, generate: bool = True) -> str | None:
        """The URDF of this job's chains only (thumb, four fingers or one), kinematics only, cached in ``urdf_dir``."""
        find = cached_urdf if generate else find_cached_urdf
        return find(self.params(), urdf_dir, **self._urdf_args())

    def store_urdf(self, urdf: str, urdf_dir: str) -> None:
        """Store ``urdf``, this job's URDF as a remote worker returned it, in the URDF cache ``urdf_dir``."""
        store_cached_urdf(self.params(), urdf_dir, urdf, **self._urdf_args())  # checksummed

    def cache_key(self, urdf: str) -> str:
        """Content hash of everything the chains' metrics depend on (not the opposition angle nor the budget)."""
        s = self.settings
        settings = {
            "thumb_step": s.step_for("thumb"),
            "finger_step": s.step_for("index"),
            "voxel_size": s.voxel_size,
            "eps": s.eps,
            "sensitivity_hold": s.sensitivity_hold,
            "first_joint_invariance": s.first_joint_invariance,
            "engine": default_engine() if s.engine is None else s.engine,
            "orientation_bins": s.bins,
            **{k: getattr(s, k) for k in _OPTIONAL if getattr(s, k) != getattr(Sampling, k)},
        }
        return content_key(
            {
                "package": __version__,
                "urdf": content_key({"text": urdf}),
                "chains": list(self.chains),
                "flexion": [list(self.hand.thumb_flexion), list(self.hand.finger_flexion)],
                "metric_settings": {k: repr(v) for k, v in settings.items()},
            }
        )


def evaluate_job(job: DesignJob, urdf_dir: str | None = None) -> tuple[str, tuple[ChainMetrics, ...], str | None]:
    """Evaluate a job: its cache key, its chains' metrics, and its URDF when ``urdf_dir`` is None (a remote worker)."""
    if not isinstance(job, DesignJob):  # a whole design of a template space (study.optimise_template.TemplateJob)
        return job.evaluate(urdf_dir)
    params = job.params()
    urdf = job.urdf(urdf_dir)
    assert urdf is not None
    hand = HandModel.from_parameters(params, urdf=urdf, chains=job.chains)
    metrics = tuple(evaluate_chain(hand, c, job.settings, lengths=job.lengths) for c in job.chains)
    return job.cache_key(urdf), metrics, (urdf if urdf_dir is None else None)
