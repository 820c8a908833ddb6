"""The ``prior`` search strategy: UODM's search with the object-blind receptacle prior as scorer.

``ours-prior`` uses it to show what UODM's object-specific part is worth end to end: the
receptacles are scored by each room-receptacle pair's mean relevance over Housekeep's training
objects (:class:`~mopor_maniskill.policies.uodm.prior.ReceptaclePrior`, shipped as
``policies/weights/uodm_prior.json``), the same scores for every object. Everything else is
:class:`~.searchers.UODMSearch`'s: ``prior`` searches as ``uodm`` does (the top-ranked
receptacle first), ``prior-belief`` as ``uodm-belief`` (the belief and the index rule).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from functools import partial

from .searchers import UODMSearch, ranker_scores, register_searcher

__all__ = ["PriorSearch", "prior_scores", "shared_prior"]

@functools.cache
def shared_prior():
    """The shipped object-blind receptacle prior, loaded once per process."""
    from mopor_maniskill.policies.uodm.prior import ReceptaclePrior

    return ReceptaclePrior.load()


def prior_scores(episode, labels: Sequence[str]) -> dict[str, dict[str, float]]:
    """The object-blind prior's scores (a :data:`~.searchers.ReceptacleScorer`)."""
    return ranker_scores(shared_prior, episode, labels)


class PriorSearch(UODMSearch):
    """:class:`~.searchers.UODMSearch` with the object-blind prior as its scorer."""

    def __init__(self, **kwargs):
        kwargs.setdefault("scorer", prior_scores)
        super().__init__(**kwargs)


register_searcher("prior", partial(PriorSearch, order="rank", algorithm1=False))  # as ``uodm``
register_searcher("prior-belief", PriorSearch)  # as ``uodm-belief``
