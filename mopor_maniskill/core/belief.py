"""A belief per unseen object: a probability over the receptacles that may hold it (docs/design.md, "Object beliefs").

Each unseen object ``o`` has a distribution ``P_o(r)`` over the receptacles ``r`` of ``R``:

- **prior** (:func:`prior_from_scores`): a receptacle scorer's scores (UODM's, or any other)
  made a distribution, ``P_o(r) ∝ exp(score(r) / T) · w(r)``, with ``w`` the product of
  ``goal_receptacle_weight`` for the object's own goal receptacle (the shuffle usually moved it
  away from there, but not always), ``articulated_weight`` for a container with doors or
  drawers and ``goal_host_weight`` for a receptacle that holds another object's goal (1
  otherwise); ``T`` is fitted by maximum likelihood of the true receptacle on
  generated episodes (``benchmarks/calibrate_search_prior.py``, see :class:`BeliefConfig`);
- **update** (:meth:`LocationBelief.observe`): Bayes' rule after a view, with the likelihood of
  *not* seeing ``o`` given ``o ∈ r`` (the miss probability of ``r``):
  ``P'_o(r) ∝ P_o(r) · miss_o(r)``, renormalised.

The miss probability comes from what the views showed of ``r`` (:func:`miss_probability`): an
object resting somewhere on ``r``'s surfaces, uniformly by area, is missed when its spot was not
in view at enough pixels for its size (the covered fraction ``c``), or when
the detector misses it anyway: ``miss = 1 - detect_prob · c``. Views of one receptacle are
strongly dependent (the same spot seen twice is no new evidence), so coverage is the *union* over
every view of the phase and each view's update is the ratio of the miss probabilities after and
before it; the product over the views is then the miss probability of their union.

A receptacle is **seen empty** for ``o`` (Algorithm 1, line 24) when ``c >= seen_empty_fraction``
and ``o`` was not seen: it leaves ``o``'s candidates.

Pure numpy; the views' coverage is measured in :mod:`mopor_maniskill.skills.coverage`.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = ["BeliefConfig", "BeliefError", "LocationBelief", "miss_probability", "prior_from_scores", "search_index"]


class BeliefError(ValueError):
    """A belief or config that breaks the contract; the message names the field."""


@dataclass(frozen=True)
class BeliefConfig:
    """How scores become a prior, views become evidence, and beliefs order the search."""

    temperature: float = 1.47
    """Softmax temperature on the scorer's scores. Fitted for the shipped UODM with the
    articulated weight below by maximum likelihood of the true receptacle:
    ``benchmarks/calibrate_search_prior.py --seeds 300 301 302 --episodes 10`` (multi-10-po,
    multi-10-fo, multi-20-po, multi-20-fo; 720 unseen objects, pools of 20.4 receptacles): mean
    log-likelihood -2.65 against -3.01 for a uniform prior and -2.81 with the weight at 1."""
    goal_receptacle_weight: float = 4.5
    """Prior weight of an object's own goal receptacle relative to the others (before
    normalising). Same calibration run: 18.9% of unseen objects rest, moved, on their own goal
    receptacle, the share a weight of 4.5 gives it."""
    articulated_weight: float = 3.16
    """Prior weight of an articulated receptacle (a container with doors or drawers) relative to
    an open-top one: what is out of sight is more often behind a door than an open top's share
    says, and a passing view never rules an inside out. Same calibration run: 70% of unseen
    objects are in one, where their share of the receptacles is 34%."""
    goal_host_weight: float = 1.0
    """Prior weight of a receptacle that holds another object's goal (known from the goal state):
    a swap member or a blocker rests on someone else's goal. Off by default: fitted (5.23, with
    the articulated weight 2.67 and ``T`` 1.26, same calibration run: 72% of unseen objects are
    on one, 36% of the receptacles) it raises the mean log-likelihood to -2.34, but on the
    development seed 4545 (10 episodes each) it changed TTL / oracle by -0.015 on multi-10-po and
    -0.004 on multi-10-fo while P.O. searches rose from 19 to 28: the base passes those
    receptacles on its carries anyway."""
    detect_prob: float = 0.9
    """Probability that an object whose spot was in view at enough pixels is detected."""
    min_object_pixels: float = 8.0
    """A surface spot counts as in view for an object when seen at a pixel scale that gives the
    object resting there at least this many pixels (its top and narrower side projected, see
    :mod:`mopor_maniskill.skills.coverage`; the detector needs 4, the margin covers partial
    occlusion and depth holes)."""
    seen_empty_fraction: float = 0.85
    """A receptacle is seen empty for an unseen object once this fraction of its resting surface
    area (the surfaces the object fits on) was in view at enough pixels (Algorithm 1, line 24)."""
    depth_tolerance_m: float = 0.03
    """A surface sample point is in view when the rendered depth at its pixel is no more than
    this in front of it (nothing between the camera and the point)."""
    sample_spacing_m: float = 0.05
    """Spacing of the sample points laid on each resting surface."""
    max_samples_per_surface: int = 600
    """Cap on a surface's sample points (the spacing grows for large surfaces)."""
    look_cost_open_m: float = 1.0
    """Index rule: the extra metres of a look at an open-top receptacle (the near looks)."""
    look_cost_articulated_m: float = 3.0
    """Index rule: the extra metres of a search of an articulated receptacle (open, look in from
    near, far and the sides, close)."""
    shared_weight: float = 1.0
    """Index rule: weight of the other unseen objects a look could show, relative to the object
    searched for (1: a look is worth the expected number of objects it finds)."""
    on_the_way: bool = True
    """Index rule: a receptacle's travel cost is its detour on the way to a known object's source
    where that is less than the direct trip (a search on the way to a pick-place is nearly free)."""
    on_the_way_objects: int = 3
    """Index rule: how many of the nearest known objects are tried as the next destination."""

    def __post_init__(self):
        for name in ("temperature", "goal_receptacle_weight", "articulated_weight", "goal_host_weight",
                     "sample_spacing_m", "min_object_pixels"):
            if not getattr(self, name) > 0:
                raise BeliefError(f"BeliefConfig.{name} must be > 0, got {getattr(self, name)}")
        for name in ("detect_prob", "seen_empty_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise BeliefError(f"BeliefConfig.{name} must be in [0, 1], got {getattr(self, name)}")


def prior_from_scores(scores: Mapping[str, float], receptacle_ids: Sequence[str], goal_receptacle: str | None,
                      config: BeliefConfig = BeliefConfig(), articulated: Collection[str] = (),
                      goal_hosts: Collection[str] = ()) -> dict[str, float]:
    """``softmax(score / T)`` over ``receptacle_ids``, the goal receptacle weighted by
    ``goal_receptacle_weight``, the ``articulated`` ones by ``articulated_weight`` and the
    ``goal_hosts`` (holding another object's goal) by ``goal_host_weight`` (a receptacle without
    a score gets the lowest score given)."""
    ids = list(receptacle_ids)
    if not ids:
        return {}
    lo = min(scores.values()) if scores else 0.0
    z = np.array([float(scores.get(r, lo)) for r in ids]) / config.temperature
    p = np.exp(z - z.max())
    for k, r in enumerate(ids):
        if r == goal_receptacle:
            p[k] *= config.goal_receptacle_weight
        if r in articulated:
            p[k] *= config.articulated_weight
        if r in goal_hosts and r != goal_receptacle:
            p[k] *= config.goal_host_weight
    p /= p.sum()
    return {r: float(v) for r, v in zip(ids, p)}


def miss_probability(covered_fraction: float, config: BeliefConfig = BeliefConfig()) -> float:
    """Probability that an object on a receptacle is not seen when ``covered_fraction`` of the
    receptacle's resting surface was in view at enough pixels for it."""
    c = min(max(float(covered_fraction), 0.0), 1.0)
    return 1.0 - config.detect_prob * c


@dataclass(frozen=True)
class LocationBelief:
    """``P_o(r)``: where one unseen object may be, over receptacle ids (sums to 1).

    ``prior`` is what the scorer said; ``probabilities`` the posterior after the views so far.
    An object that was seen has no belief (it is where it was seen)."""

    object_id: str
    prior: Mapping[str, float]
    probabilities: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self):
        if not self.probabilities:
            object.__setattr__(self, "probabilities", dict(self.prior))
        for what, d in (("prior", self.prior), ("probabilities", self.probabilities)):
            v = np.array(list(d.values()), float)
            if len(v) and (not np.isfinite(v).all() or (v < 0).any() or abs(v.sum() - 1.0) > 1e-6):
                raise BeliefError(f"LocationBelief {self.object_id}: {what} must be >= 0 and sum to 1 (sum {v.sum()})")

    @classmethod
    def from_scores(cls, object_id: str, scores: Mapping[str, float], receptacle_ids: Sequence[str],
                    goal_receptacle: str | None, config: BeliefConfig = BeliefConfig(),
                    articulated: Collection[str] = (), goal_hosts: Collection[str] = ()) -> LocationBelief:
        return cls(object_id, prior_from_scores(scores, receptacle_ids, goal_receptacle, config, articulated,
                                                goal_hosts))

    def probability(self, receptacle_id: str) -> float:
        return float(self.probabilities.get(receptacle_id, 0.0))

    def observe(self, miss: Mapping[str, float]) -> LocationBelief:
        """Bayes after a view in which the object was not seen: ``miss[r]`` is the probability of
        not seeing it there given it is in ``r`` (receptacles not named: 1, the view said nothing
        about them). When every receptacle is ruled out the belief falls back to the prior
        restricted to the least-ruled-out ones (the evidence contradicts the model)."""
        ids = list(self.probabilities)
        p = np.array([self.probabilities[r] for r in ids], float)
        lik = np.array([min(max(float(miss.get(r, 1.0)), 0.0), 1.0) for r in ids])
        post = p * lik
        if post.sum() <= 1e-12:
            post = np.array([self.prior[r] for r in ids], float) * (lik >= lik.max() - 1e-12)
        post /= post.sum()
        return LocationBelief(self.object_id, self.prior, {r: float(v) for r, v in zip(ids, post)})

    def without(self, receptacle_ids) -> LocationBelief:
        """The belief conditioned on the object not being in ``receptacle_ids`` (searched and
        tried): their probability is set to 0 and the rest renormalised; unchanged when nothing
        would be left."""
        gone = set(receptacle_ids)
        left = {r: v for r, v in self.probabilities.items() if r not in gone}
        s = sum(left.values())
        if not left or s <= 1e-12:
            return self
        return LocationBelief(self.object_id, self.prior, {r: v / s for r, v in left.items()})

    def ranked(self, min_probability: float = 0.0) -> list[tuple[str, float]]:
        """(receptacle id, probability), most probable first, at least ``min_probability``."""
        return sorted(((r, float(v)) for r, v in self.probabilities.items() if v >= min_probability),
                      key=lambda t: (-t[1], t[0]))


def search_index(oid: str, beliefs: Mapping[str, LocationBelief], cost_m: Mapping[str, float],
                 shared_weight: float = 1.0) -> dict[str, float]:
    """The index rule for the next receptacle to search for ``oid``: for each receptacle ``r`` it
    may be in, ``(P_oid(r) + shared_weight · Σ_{o ≠ oid} P_o(r)) / cost_m[r]``, the expected number
    of unseen objects a look at ``r`` shows per metre of travel (the probability-over-cost rule of
    optimal search, summed over the objects one look serves). Higher is better; receptacles with
    no probability for ``oid`` or no finite cost are left out."""
    own = beliefs[oid]
    out = {}
    for r, p in own.probabilities.items():
        c = float(cost_m.get(r, math.inf))
        if p <= 0 or not math.isfinite(c):
            continue
        others = sum(b.probability(r) for o, b in beliefs.items() if o != oid)
        out[r] = (p + shared_weight * others) / max(c, 1e-3)
    return out
