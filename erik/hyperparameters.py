"""ERIK hyperparameters Λ (paper §3.5, Table 2) as one frozen value."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, NamedTuple

import numpy as np

from .errors import SolverError


@dataclass(frozen=True)
class Hyperparameters:
    """Configuration of the ERIK solver.

    The paper fixes the weights and the threshold (§4.0.1). It leaves the rest open
    (docs/conventions.md §5); our defaults and the reason for each:

    Attributes:
        orientation_weight: w_o of Eq. 19 (paper: 1.0).
        posture_weight: w_p of Eq. 19 (paper: 0.2).
        threshold: Acceptance threshold Λ_Thresholdε on the combined error (paper: 0.04).
        error_aggravation: α of Eq. 21–22. Not given by the paper; 1.2 punishes a bend
            near the end-point a little more than one near the root, as §3.6 intends.
        max_iterations: Λ_MaxERIKIterations. Table 8's highest observed count is 13; 15
            leaves room above it. At most 10**6.
        max_ccd_iterations: Λ_MaxCCDIterations for CCD and BWCD (§3.2: BWCD usually needs
            fewer than 5); 10. At most 10**6.
        ccd_precision: Λ_CCDPrecision on ε = (1 − t·e)/2 (Algorithm 20); 1e-6 ≈ 0.11° of
            aiming error.
        disturbance: Λ_Disturbanceθ [rad] used by AvoidEdges and the offset trick; 1°.
        lalut_step: Sweep step of the LALUT [rad] (paper suggests π/180); π/360 halves the
            interpolation error at twice the (one-off) construction cost.
        seed: Seed of the non-convergence offset trick's disturbance and of the rescue's
            random seeds, so that results are deterministic; 0 to 2**31 − 1.
        symmetric_endpoint, avoid_edges, nonconv_offset_trick, nonconv_ccd_trick: the
            four extensions of §3.9 (all on, as in the paper's evaluation).
        posture_refinement: Beyond the paper (docs/erik-algorithm.md, "Posture
            refinement and rescue"): after the pipeline, a descent of the combined error
            along the orientation solutions (null-space steps with a Gauss–Newton
            correction, within the limits), then a certifying coordinate pass, so the
            result is a local optimum of Eq. 19 at 1e-4 rad per joint; then the posture
            itself (clamped) is scored and, when lower, refined from (a target the
            posture already faces gives the posture back). ``False`` is the paper's
            algorithm exactly (today's results bit for bit): no refinement and no rescue.
        rescue: Beyond the paper, only with ``posture_refinement``: more seeds, each
            refined, the best kept (docs/erik-algorithm.md, "Posture refinement and
            rescue"): while the refined result is above 0.125 × threshold, the sign
            seeds (for every bender, the posture with that bender negated; the
            lowest after its descent refined in full); while it is
            above 0.25 × threshold, the pair seeds (the posture with two benders
            negated, likewise); while it is above 0.125 × threshold, 8 random seeds
            drawn from the target and the posture (half of them keep the posture's bend
            sizes); while it is above half of ``rescue_fraction ×
            threshold``, the twisters' half-turn alternatives; while above
            ``rescue_fraction × threshold``, the clamped posture, the zero pose and the
            branch seeds (the posture moved by a few orientation-only DLS steps toward
            the target and toward its SymmetricEndpoint twin); while above 2.5 ×
            threshold (a target out of reach), 8 uniform random seeds more.
            ``False`` is the refinement alone, ≈ 5 × faster on uniform C pairs
            (kernel mean, docs/erik-algorithm.md).
        rescue_fraction: the clamped-posture, zero-pose and branch seeds run when the
            refined error is above ``rescue_fraction × threshold``, the half-turn seeds
            above half of it; 0.5 (on uniform C samples mean
            combined 0.01848 at 1.0, 0.01777 at 0.5 before the mirror seed; 1.0 rescues
            only above the threshold). The kernel-time cost of each seed is measured in
            docs/erik-algorithm.md.
        continuity_tolerance: Beyond the paper, only with ``posture_refinement`` and a
            ``previous`` solution (docs/erik-algorithm.md, "Continuity"): candidates
            whose combined error is within this of the best count as tied, and of the
            tied ones the nearest to ``previous`` wins; 1e-3.
    """

    orientation_weight: float = 1.0
    posture_weight: float = 0.2
    threshold: float = 0.04
    error_aggravation: float = 1.2
    max_iterations: int = 15
    max_ccd_iterations: int = 10
    ccd_precision: float = 1e-6
    disturbance: float = math.pi / 180.0
    lalut_step: float = math.pi / 360.0
    seed: int = 0
    symmetric_endpoint: bool = True
    avoid_edges: bool = True
    nonconv_offset_trick: bool = True
    nonconv_ccd_trick: bool = True
    posture_refinement: bool = True
    rescue: bool = True
    continuity_tolerance: float = 1e-3
    rescue_fraction: float = 0.5

    def __new__(cls, *args: Any, **kwargs: Any) -> Hyperparameters:
        # Names are checked here, before the dataclass's __init__, so that an unknown or
        # repeated one is a SolverError like every other bad value (and like replace's).
        names = [f.name for f in fields(cls)]
        if len(args) > len(names):
            raise SolverError(f"Hyperparameters takes at most {len(names)} values by position, got {len(args)}")
        unknown = sorted(set(kwargs) - set(names))
        if unknown:
            raise SolverError(f"unknown hyperparameter(s) {unknown}; known: {sorted(names)}")
        twice = sorted(set(kwargs) & set(names[: len(args)]))
        if twice:
            raise SolverError(f"hyperparameter(s) {twice} given both by position and by name")
        return super().__new__(cls)

    def __post_init__(self) -> None:
        for f in _FLOATS:
            v = getattr(self, f)
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise SolverError(f"hyperparameter {f} must be a number, got {type(v).__name__} {v!r}")
            v = float(v)
            if not math.isfinite(v) or v < 0:
                raise SolverError(f"hyperparameter {f} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, f, v)
        for f in _INTS:
            v = getattr(self, f)
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
                raise SolverError(f"hyperparameter {f} must be an integer, got {type(v).__name__} {v!r}")
            low = 0 if f == "seed" else 1
            high = _INT_HIGH[f]
            if not low <= v <= high:
                raise SolverError(f"hyperparameter {f} must be an integer in [{low}, {high}], got {v!r}{_INT_WHY[f]}")
            object.__setattr__(self, f, int(v))
        for f in _BOOLS:
            v = getattr(self, f)
            if not isinstance(v, (bool, np.bool_)):
                raise SolverError(f"hyperparameter {f} must be True or False, got {type(v).__name__} {v!r}")
            object.__setattr__(self, f, bool(v))
        if self.error_aggravation <= 0:
            raise SolverError(f"hyperparameter error_aggravation must be > 0, got {self.error_aggravation}")
        if not (0 < self.lalut_step <= 0.1):
            raise SolverError(f"hyperparameter lalut_step must be in (0, 0.1] rad, got {self.lalut_step}")

    def replace(self, **changes: Any) -> Hyperparameters:
        """A copy with some fields changed (unknown names raise SolverError)."""
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """Every field by name."""
        return asdict(self)

    def kernel_params(self) -> KernelParams:
        """The kernels' view of these values (``KernelParams``, one named bundle)."""
        return KernelParams(
            self.orientation_weight,
            self.posture_weight,
            self.threshold,
            self.error_aggravation,
            self.ccd_precision,
            self.disturbance,
            float(self.seed),
            self.max_iterations,
            self.max_ccd_iterations,
            self.symmetric_endpoint,
            self.avoid_edges,
            self.nonconv_offset_trick,
            self.nonconv_ccd_trick,
            self.posture_refinement,
            self.posture_refinement and self.rescue,
            self.continuity_tolerance,
            self.rescue_fraction * self.threshold,
        )


_FLOATS = (
    "orientation_weight",
    "posture_weight",
    "threshold",
    "error_aggravation",
    "ccd_precision",
    "disturbance",
    "lalut_step",
    "continuity_tolerance",
    "rescue_fraction",
)
_INTS = ("max_iterations", "max_ccd_iterations", "seed")
#: Largest accepted value of each integer: the iteration counts are bounded far above any
#: use (each iteration costs microseconds); the seed reaches the kernels' sine hash
#: (``erik._erik_base.hash01``) added to terms of order 1 in a float64, which keeps
#: distinct draws up to ≈ 10¹² and loses them near 10¹⁵: 2**31 − 1 leaves a wide margin.
_INT_HIGH = {"max_iterations": 10**6, "max_ccd_iterations": 10**6, "seed": 2**31 - 1}
_INT_WHY = {
    "max_iterations": "",
    "max_ccd_iterations": "",
    "seed": " (the seed enters the kernels' float64 hash; larger ones would draw alike)",
}
_BOOLS = (
    "symmetric_endpoint",
    "avoid_edges",
    "nonconv_offset_trick",
    "nonconv_ccd_trick",
    "posture_refinement",
    "rescue",
)


class KernelParams(NamedTuple):
    """``Hyperparameters`` as the compiled kernels read them (a numba-typed named tuple).

    Field names follow the hyperparameters; ``rescue`` is already ANDed with
    ``refine`` (the rescue refines each of its seeds); ``tie`` is ``continuity_tolerance``,
    ``rescue_level`` is ``rescue_fraction × threshold``.
    """

    w_orientation: float
    w_posture: float
    threshold: float
    alpha: float
    ccd_precision: float
    delta: float
    seed: float
    max_iterations: int
    max_ccd: int
    symmetric: bool
    avoid_edges: bool
    offset_trick: bool
    ccd_trick: bool
    refine: bool
    rescue: bool
    tie: float
    rescue_level: float
