"""An explicit registry of planners: name -> factory. Duplicate names are rejected.

A factory takes keyword options (e.g. ``checkpoint`` for ``dsg-cql``, ``mdp`` for the
privileged ``oracle``) and returns a fresh :class:`~mopor_maniskill.core.planning.Planner`.
"""

from __future__ import annotations

from collections.abc import Callable

from mopor_maniskill.core.planning import Planner

from .baselines import HeuristicPlanner, NearestPlanner, RandomPlanner
from .lookahead import QBeamPlanner
from .oracle import OraclePlanner
from .policy import DSGCQLPlanner

PlannerFactory = Callable[..., Planner]
_REGISTRY: dict[str, PlannerFactory] = {}


class RegistryError(KeyError):
    """Unknown or duplicate planner name."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


def register(name: str, factory: PlannerFactory) -> None:
    if name in _REGISTRY:
        raise RegistryError(f"planner {name!r} is already registered")
    _REGISTRY[name] = factory


def make_planner(name: str, **options) -> Planner:
    if name not in _REGISTRY:
        raise RegistryError(f"unknown planner {name!r}; known: {sorted(_REGISTRY)}")
    return _REGISTRY[name](**options)


def planner_names() -> list[str]:
    return list(_REGISTRY)


def _dsg_cql(checkpoint=None, **_):
    return DSGCQLPlanner(checkpoint=checkpoint)


def _dsg_cql_lookahead(checkpoint=None, **_):
    return QBeamPlanner(checkpoint=checkpoint)


def _oracle(mdp=None, route_cost=None, **_):
    if mdp is None:
        raise RegistryError("planner 'oracle' is privileged: pass mdp=<RearrangementMDP>")
    return OraclePlanner(mdp, route_cost=route_cost)


def _simple(cls: Callable[[], Planner]) -> PlannerFactory:
    def factory(**_):
        return cls()
    return factory


register("dsg-cql", _dsg_cql)
register("dsg-cql-beam", _dsg_cql_lookahead)
register("hp", _simple(HeuristicPlanner))
register("nearest", _simple(NearestPlanner))
register("random", _simple(RandomPlanner))
register("oracle", _oracle)
