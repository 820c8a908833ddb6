"""The env's default ManiSkill ``render_backend``: the GPU where SAPIEN finds a CUDA device, else the CPU.

ManiSkill's own default (``"gpu"``) on a machine without CUDA falls back to the CPU renderer and
logs, for every env made, that rendering might be disabled. Rendering is not disabled there
(SAPIEN renders on the CPU through Vulkan, e.g. Mesa's lavapipe), so the env asks for the CPU
device itself and the user never reads that warning. The renderer is the same one ManiSkill's
fallback picks (``sapien.Device("cpu")``), so images do not change. An explicit
``render_backend=`` kwarg always wins.
"""

from __future__ import annotations

import functools

import sapien

__all__ = ["default_render_backend"]


@functools.lru_cache(maxsize=1)
def default_render_backend() -> str:
    """``"gpu"`` when SAPIEN finds a CUDA device, else ``"cpu"`` (probed once per process)."""
    try:
        sapien.Device("cuda")
    except RuntimeError:  # SAPIEN: 'failed to find device "cuda"'
        return "cpu"
    return "gpu"
