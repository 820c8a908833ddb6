"""The env's renderer: which device it asks for, and a renderer kept warm between envs.

:func:`default_render_backend`: the GPU where SAPIEN finds a CUDA device, else the CPU.
ManiSkill's own default (``"gpu"``) on a machine without CUDA falls back to the CPU renderer and
logs, for every env made, that rendering might be disabled. Rendering is not disabled there
(SAPIEN renders on the CPU through Vulkan, e.g. Mesa's lavapipe), so the env asks for the CPU
device itself and the user never reads that warning. The renderer is the same one ManiSkill's
fallback picks (``sapien.Device("cpu")``), so images do not change. An explicit
``render_backend=`` kwarg always wins.

:func:`keep_renderer_warm`: see ``_WARM`` below.
"""

from __future__ import annotations

import functools
import os

import sapien

__all__ = ["default_render_backend", "keep_renderer_warm", "release_warm_renderers", "warm_render_devices"]


@functools.lru_cache(maxsize=1)
def default_render_backend() -> str:
    """``"gpu"`` when SAPIEN finds a CUDA device, else ``"cpu"`` (probed once per process)."""
    try:
        sapien.Device("cuda")
    except RuntimeError:  # SAPIEN: 'failed to find device "cuda"'
        return "cpu"
    return "gpu"


# One idle RenderSystem per render device, held for the life of the process. SAPIEN frees its
# renderer, and with it the shader pipelines compiled for the first picture (seconds on a quiet
# 2-core machine with lavapipe, 30-50 s on a busy one), when the last RenderSystem goes; so
# without this every env made after the previous one was closed (one env per episode) pays
# that again. Dropped before a fork, so a forked child inherits no more renderer than it did
# without this (a child forked after the parent rendered hangs either way: use "spawn").
_WARM: dict[str, sapien.render.RenderSystem] = {}


def keep_renderer_warm(device: sapien.Device | None) -> None:
    """Hold one RenderSystem on ``device`` (none for ``None``: rendering off) until the process
    forks or exits, so the next env on it starts without recompiling its shaders."""
    if device is None:
        return
    key = repr(device)
    if key not in _WARM:
        _WARM[key] = sapien.render.RenderSystem(device)


def warm_render_devices() -> tuple[str, ...]:
    """The devices (``repr``) a RenderSystem is held on."""
    return tuple(_WARM)


def release_warm_renderers() -> None:
    """Drop the held RenderSystems (SAPIEN frees the renderer once no env uses it either)."""
    _WARM.clear()


os.register_at_fork(before=release_warm_renderers)
