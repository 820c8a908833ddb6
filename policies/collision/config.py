"""Configuration of collision resolution and the CEM buffer search."""

from __future__ import annotations

import math
from dataclasses import dataclass

from mopor_maniskill.core.boxes import FootprintMode

__all__ = ["DEFAULT_CEM", "CEMConfig"]


@dataclass(frozen=True)
class CEMConfig:
    """Collision detection and CEM buffer-search settings.

    CEM (paper, Eq. 3): each iteration draws ``n_samples`` (N_f) free cells of ``M^R`` from a
    Gaussian restricted to the free cells, scores them with F(p) = exp(-||p - p_target||) when the
    buffer footprint at p is valid and 0 otherwise, and refits the Gaussian to the best
    ``n_elite`` (M_f). The best valid cell seen is the buffer.
    """

    n_samples: int = 96
    """N_f: cells drawn per CEM iteration."""
    n_elite: int = 12
    """M_f <= N_f: best cells the Gaussian is refitted to."""
    max_iterations: int = 8
    """CEM iterations per buffer search (the deterministic bound)."""
    time_budget_s: float | None = None
    """Optional wall-clock cap per buffer search (CEM stops early when it is spent). None, the
    default: only ``max_iterations`` bounds it, so the buffers depend on the seed alone. A cap
    makes them depend on the machine's load: a loaded core can cut a search short."""
    init_std_m: float = 0.2
    """Standard deviation (per axis, metres) of the first Gaussian, centred on the target. The
    defaults (N_f=96, M_f=12, 8 iterations, 0.2 m) were picked on synthetic seeds 0-29 of
    ``benchmarks/cem_quality.py``; the figure it reports uses other seeds."""
    min_std_m: float = 0.02
    """Floor on the refitted standard deviation so the search never collapses to a point."""
    search_radius_m: float | None = 3.0
    """CEM only considers cells within this distance of the target (F < exp(-3) = 0.05 beyond);
    ``None`` for the whole grid. The exhaustive fallback always looks at the whole grid."""
    overlap_tol_m: float = 1e-3
    """Boxes must interpenetrate by more than this to count as overlapping (touching is fine)."""
    clearance_m: float = 0.0
    """Extra margin added around a buffer footprint when testing it against other boxes."""
    footprint_mode: FootprintMode = "obb"
    """``obb``: exact rotated footprints; ``aabb``: the paper's enclosing axis-aligned
    rectangles."""
    rest_z_tol_m: float = 0.05
    """A box rests on a surface when its bottom is within this of the surface height."""
    exhaustive_fallback: bool = True
    """When CEM finds no valid buffer, score every free cell of M^R before trying floor areas."""

    def __post_init__(self):
        if self.n_samples < 1:
            raise ValueError(f"CEMConfig.n_samples must be >= 1, got {self.n_samples}")
        if not 1 <= self.n_elite <= self.n_samples:
            raise ValueError(
                f"CEMConfig.n_elite must be in [1, n_samples={self.n_samples}], got {self.n_elite}"
            )
        if self.max_iterations < 1:
            raise ValueError(f"CEMConfig.max_iterations must be >= 1, got {self.max_iterations}")
        if self.time_budget_s is not None and not (self.time_budget_s > 0 and math.isfinite(self.time_budget_s)):
            raise ValueError(f"CEMConfig.time_budget_s must be a positive number or None, got {self.time_budget_s!r}")
        for name in ("init_std_m", "min_std_m"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"CEMConfig.{name} must be a positive number, got {v!r}")
        if self.search_radius_m is not None and not self.search_radius_m > 0:
            raise ValueError(
                f"CEMConfig.search_radius_m must be positive or None, got {self.search_radius_m!r}"
            )
        if self.overlap_tol_m < 0 or self.clearance_m < 0 or self.rest_z_tol_m < 0:
            raise ValueError(
                "CEMConfig tolerances (overlap_tol_m, clearance_m, rest_z_tol_m) must be >= 0"
            )
        if self.footprint_mode not in ("obb", "aabb"):
            raise ValueError(
                f"CEMConfig.footprint_mode must be 'obb' or 'aabb', got {self.footprint_mode!r}"
            )


DEFAULT_CEM = CEMConfig()
"""The default settings (a shared frozen instance)."""
