"""The evaluation methods: one registry of (perception, search, planner) combinations.

The paper's Table 1 compares its full method with ablations; we add a full-knowledge oracle.
A method is data, not code: the runner (:mod:`.runner`) reads its fields. A new method is one
:func:`register` line (duplicate names are rejected). A method of your own needs no edit of
the package: name it as ``module:ATTRIBUTE`` (a :class:`Method` in an importable module) to
``mopor eval --methods``; its ``search`` and ``planner`` may be ``module:Class`` too (see
docs/design.md, Plugging in a method).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Literal

__all__ = ["Method", "MethodError", "get_method", "load_object", "method_names", "register"]

Perception = Literal["gt", "rgbd", "learned"]


class MethodError(KeyError):
    """Unknown or duplicate method name."""

    def __str__(self) -> str:
        return str(self.args[0])


@dataclass(frozen=True)
class Method:
    """One row of Table 1.

    ``perception``: 'rgbd' (geometry from depth, labels from the simulator's segmentation),
    'learned' (labels and instances from the learned segmenter on RGB-D, geometry from depth)
    or 'gt' (simulator poses). ``search``: a
    search strategy of :mod:`.searchers` ('uodm-belief': UODM's scores as a belief per unseen
    object, searched by the index rule; 'random-a1': uniformly random receptacle order;
    'coverage': explore before rearranging, never opening a receptacle,
    'oracle': every object's current position is known from the start) or ``module:Class``.
    ``planner``: a :func:`mopor_maniskill.policies.planner.registry.make_planner` name, 'oracle'
    (the optimal full-knowledge order) or ``module:Class`` (a planner with ``reset(seed)`` and
    ``act(state) -> Action``).
    """

    name: str
    perception: Perception
    search: str
    planner: str
    description: str

    def __post_init__(self):
        if self.perception not in ("gt", "rgbd", "learned"):
            raise MethodError(f"method {self.name}: perception must be 'gt', 'rgbd' or 'learned', "
                              f"got {self.perception!r}")
        if (self.search == "oracle") != (self.planner == "oracle"):
            raise MethodError(f"method {self.name}: the oracle planner needs oracle search (full knowledge) and back")


_REGISTRY: dict[str, Method] = {}


def register(method: Method) -> Method:
    if method.name in _REGISTRY:
        raise MethodError(f"method {method.name!r} is already registered")
    _REGISTRY[method.name] = method
    return method


def get_method(name: str) -> Method:
    """A registered method, or the :class:`Method` that ``module:ATTRIBUTE`` names."""
    if name in _REGISTRY:
        return _REGISTRY[name]
    if ":" in name:
        obj = load_object(name)
        if not isinstance(obj, Method):
            raise MethodError(f"method {name!r} names a {type(obj).__name__}, not a Method")
        return obj
    raise MethodError(f"unknown method {name!r}; known: {method_names()} (or module:ATTRIBUTE)")


def load_object(spec: str):
    """The object ``module:attribute`` names (the module must be importable)."""
    module, _, attr = spec.partition(":")
    if not module or not attr:
        raise MethodError(f"{spec!r} is not of the form module:attribute")
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise MethodError(f"cannot import {module!r} for {spec!r}: {exc}") from exc
    try:
        return getattr(mod, attr)
    except AttributeError:
        raise MethodError(f"module {module!r} has no attribute {attr!r}") from None


def method_names() -> list[str]:
    return list(_REGISTRY)


register(Method("ours", "learned", "uodm-belief", "dsg-cql",
                "the paper's planner: learned perception (labels and instances from our RGB-D segmenter), UODM's belief "
                "per unseen object searched by the index rule, CEM buffers, DSG-CQL"))
register(Method("ours-gt", "gt", "uodm-belief", "dsg-cql", "ours with ground-truth perception"))
register(Method("ours-rgbd", "rgbd", "uodm-belief", "dsg-cql",
                "ours with the simulator's segmentation labels (boxes from depth): ours before the learned detector"))
register(Method("ours-rs", "learned", "random-a1", "dsg-cql", "ours with uniformly random receptacle search"))
register(Method("ours-ge", "learned", "frontier", "dsg-cql",
                "ours with frontier exploration instead of UODM, before any rearranging; never opens a receptacle"))
register(Method("ours-prior", "learned", "prior-belief", "dsg-cql",
                "ours with UODM replaced by the object-blind receptacle prior (Housekeep train means)"))
register(Method("ours-hp", "learned", "uodm-belief", "hp", "ours with the greedy planner (agent->object + object->goal)"))
register(Method("oracle", "gt", "oracle", "oracle",
                "full knowledge of every object; the optimal order, executed by the same skills"))
