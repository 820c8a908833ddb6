"""The ``prior`` search strategy: UODM's search with the object-blind receptacle prior as scorer.

``ours-prior`` uses it to show what UODM's object-specific part is worth end to end: the
receptacles are ordered by each room-receptacle pair's mean relevance over Housekeep's training
objects (:class:`~mopor_maniskill.policies.uodm.prior.ReceptaclePrior`, shipped as
``policies/weights/uodm_prior.json``), the same order for every object. Everything else (the
goal receptacle last, how a search is executed) is :class:`~.searchers.UODMSearch`'s.
"""

from __future__ import annotations

from .searchers import UODMSearch, register_searcher

__all__ = ["PriorSearch", "shared_prior"]

_PRIOR = None


def shared_prior():
    """The shipped object-blind receptacle prior, loaded once per process."""
    global _PRIOR
    if _PRIOR is None:
        from mopor_maniskill.policies.uodm.prior import ReceptaclePrior

        _PRIOR = ReceptaclePrior.load()
    return _PRIOR


class PriorSearch(UODMSearch):
    """Receptacles by the object-blind prior's score, best first (ties: the world model's order)."""

    def scorer(self):
        return shared_prior()


register_searcher("prior", PriorSearch)
