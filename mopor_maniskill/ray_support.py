"""Ray, the optional dependency of the distributed backends (``pip install -e '.[ray]'``).

What the two users of Ray share, in one place: ``mopor planner train --backend ray``
(:mod:`mopor_maniskill.policies.planner.distributed`) and the ``ray`` backend of the evaluation
(:mod:`mopor_maniskill.eval.backends`). Ray itself is imported by :func:`import_ray` only, so
importing this module costs nothing and works without Ray.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from types import ModuleType

__all__ = ["RAY_INSTALL", "RayMissingError", "import_ray", "install_hint", "ray_runtime"]

RAY_INSTALL = "pip install -e '.[ray]'  (or: pip install 'mopor-maniskill[ray]')"
"""How to install Ray with this package."""


class RayMissingError(ImportError):
    """Ray was asked for but is not installed; the message names what needed it and how to install it."""


def install_hint(feature: str) -> str:
    """``"<feature> needs Ray, an optional dependency: pip install ..."``."""
    return f"{feature} needs Ray, an optional dependency: {RAY_INSTALL}"


def import_ray(feature: str) -> ModuleType:
    """The ``ray`` module; :class:`RayMissingError` (``install_hint(feature)``) when it is not installed."""
    try:
        import ray  # the optional dependency: imported here only, when asked for
    except ImportError as exc:
        raise RayMissingError(install_hint(feature)) from exc
    return ray


@contextmanager
def ray_runtime(feature: str, *, address: str | None = None, num_cpus: int = 1) -> Iterator[ModuleType]:
    """An initialised Ray for the ``with`` block, yielded as the ``ray`` module.

    A Ray that is already initialised is used as it is and left running; otherwise
    ``ray.init(address=address)`` joins an existing cluster (``"auto"``, ``"ray://host:10001"``),
    or, without ``address``, ``ray.init(num_cpus=num_cpus, include_dashboard=False)`` starts a local
    one. Ray started here is shut down when the block ends, whatever way it ends.
    """
    ray = import_ray(feature)
    owned = not ray.is_initialized()
    if owned:
        if address:
            ray.init(address=address)
        else:
            ray.init(num_cpus=num_cpus, include_dashboard=False)
    try:
        yield ray
    finally:
        if owned:
            ray.shutdown()
