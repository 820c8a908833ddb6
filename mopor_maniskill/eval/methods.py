"""The evaluation methods: one registry of (perception, search, planner) combinations.

The paper's Table 1 compares its full method with ablations; we add a full-knowledge oracle.
A method is data, not code: the runner (:mod:`.runner`) reads its fields. A new method is one
:func:`register` line (duplicate names are rejected).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["Method", "MethodError", "get_method", "method_names", "register"]

Perception = Literal["gt", "rgbd"]
SearchPolicy = Literal["uodm", "random", "coverage", "oracle"]


class MethodError(KeyError):
    """Unknown or duplicate method name."""

    def __str__(self) -> str:
        return str(self.args[0])


@dataclass(frozen=True)
class Method:
    """One row of Table 1.

    ``perception``: 'rgbd' (geometry from depth) or 'gt' (simulator poses). ``search``: where
    unseen objects are looked for: 'uodm' (ranked by UODM), 'random' (uniformly random
    receptacle order), 'coverage' (explore before rearranging: a greedy tour of viewpoints
    while any object is unseen, never opening a receptacle) or 'oracle' (every object's
    current position is known from the start). ``planner``: a
    :func:`mopor_maniskill.policies.planner.registry.make_planner` name, or 'oracle' (the
    optimal full-knowledge order).
    """

    name: str
    perception: Perception
    search: SearchPolicy
    planner: str
    description: str

    def __post_init__(self):
        if self.perception not in ("gt", "rgbd"):
            raise MethodError(f"method {self.name}: perception must be 'gt' or 'rgbd', got {self.perception!r}")
        if self.search not in ("uodm", "random", "coverage", "oracle"):
            raise MethodError(f"method {self.name}: unknown search policy {self.search!r}")
        if (self.search == "oracle") != (self.planner == "oracle"):
            raise MethodError(f"method {self.name}: the oracle planner needs oracle search (full knowledge) and back")


_REGISTRY: dict[str, Method] = {}


def register(method: Method) -> Method:
    if method.name in _REGISTRY:
        raise MethodError(f"method {method.name!r} is already registered")
    _REGISTRY[method.name] = method
    return method


def get_method(name: str) -> Method:
    if name not in _REGISTRY:
        raise MethodError(f"unknown method {name!r}; known: {method_names()}")
    return _REGISTRY[name]


def method_names() -> list[str]:
    return list(_REGISTRY)


register(Method("ours", "rgbd", "uodm", "dsg-cql",
                "the paper's planner: rgbd perception, UODM search, CEM buffers, DSG-CQL"))
register(Method("ours-gt", "gt", "uodm", "dsg-cql", "ours with ground-truth perception"))
register(Method("ours-rs", "rgbd", "random", "dsg-cql", "ours with uniformly random receptacle search"))
register(Method("ours-ge", "rgbd", "coverage", "dsg-cql",
                "ours with coverage exploration instead of UODM; never opens a receptacle"))
register(Method("ours-hp", "rgbd", "uodm", "hp", "ours with the greedy planner (agent->object + object->goal)"))
register(Method("oracle", "gt", "oracle", "oracle",
                "full knowledge of every object; the optimal order, executed by the same skills"))
