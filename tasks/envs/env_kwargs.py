"""Checks on the gym.make kwargs of MoPOR-Rearrange-v1, run before the simulator is touched.

A bad value raises :class:`EnvKwargError` (a ``ValueError``) that names the kwarg and what it
accepts, instead of a numpy, torch or SAPIEN error from deep inside scene building.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

from mani_skill.agents.registration import REGISTERED_AGENTS
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.envs.utils.observations import ALL_VISUAL_TEXTURES

from mopor_maniskill.core.asset_tiers import ASSET_TIERS, check_asset_tier
from mopor_maniskill.core.object_catalog import OBJECT_CATEGORIES

from ..agents.mobile_base import MoPORBase
from ..assets.real import RealAssetLibrary

#: The largest ``n_objects``: the default episode draws each object category at most once.
MAX_OBJECTS = len(OBJECT_CATEGORIES)
#: ManiSkill's render modes (``BaseEnv.metadata``); gymnasium only warns about another one, and
#: ``env.render()`` then fails.
RENDER_MODES = tuple(BaseEnv.metadata["render_modes"])
#: The ManiSkill kwargs that override camera settings, each checked like ``sensor_configs``.
CAMERA_CONFIG_KWARGS = ("sensor_configs", "human_render_camera_configs", "viewer_camera_configs")
#: Tokens a ``+``-joined obs mode may combine (``"rgb+normal"``, ``"rgb+depth+state"``).
OBS_MODE_TOKENS = (*ALL_VISUAL_TEXTURES, "state", "state_dict")

__all__ = ["ASSET_TIERS", "MAX_OBJECTS", "EnvKwargError", "EnvKwargs", "check_env_kwargs", "require_asset_tier"]


class EnvKwargError(ValueError):
    """A kwarg of ``gym.make("MoPOR-Rearrange-v1", ...)`` is out of range.

    ``kwarg`` names it (key on that, not on the message), ``value`` is what was given and
    ``allowed`` says what the kwarg accepts."""

    def __init__(self, kwarg: str, value: Any, allowed: str, detail: str = ""):
        self.kwarg = kwarg
        self.value = value
        self.allowed = allowed
        shown = repr(value)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        msg = f"MoPOR-Rearrange-v1: {kwarg}={shown} is not allowed; {kwarg} must be {allowed}"
        super().__init__(f"{msg} ({detail})" if detail else msg)


@dataclass(frozen=True)
class EnvKwargs:
    """The env's own kwargs after the checks, as plain ints."""

    layout_seed: int | None
    n_rooms: int
    n_objects: int
    camera_width: int
    camera_height: int


def _int_in_range(kwarg: str, value: Any, lo: int, hi: int | None = None) -> int:
    allowed = f"an int >= {lo}" if hi is None else f"an int from {lo} to {hi}"
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise EnvKwargError(kwarg, value, allowed)
    if value < lo or (hi is not None and value > hi):
        raise EnvKwargError(kwarg, value, allowed)
    return int(value)


def _check_obs_mode(obs_mode: Any, supported: tuple[str, ...]) -> None:
    named = tuple(m for m in supported if m != "any_textures")
    allowed = f"None (ManiSkill's default, {supported[0]!r}), one of {named}"
    if "any_textures" in supported:
        allowed += f" or a '+'-joined combination of {OBS_MODE_TOKENS} with at least one texture"
    if obs_mode is None or obs_mode in named:
        return
    if not isinstance(obs_mode, str):
        raise EnvKwargError("obs_mode", obs_mode, allowed)
    tokens = obs_mode.split("+")
    if ("any_textures" in supported and all(t in OBS_MODE_TOKENS for t in tokens)
            and len(set(tokens)) == len(tokens) and any(t in ALL_VISUAL_TEXTURES for t in tokens)):
        return
    raise EnvKwargError("obs_mode", obs_mode, allowed)


def _agent_class(robot_uids: Any) -> type | None:
    if isinstance(robot_uids, type):
        return robot_uids
    if isinstance(robot_uids, str) and robot_uids in REGISTERED_AGENTS:
        return REGISTERED_AGENTS[robot_uids].agent_cls
    return None


def require_asset_tier(tier: Any, flag: str = "--asset-tier") -> None:
    """What a command checks before it builds its first env: ``tier`` is known
    (:class:`~mopor_maniskill.core.asset_tiers.AssetTierError`) and, for ``real``, its sources
    are installed (:class:`~mopor_maniskill.tasks.assets.real.MissingRealAssetsError`, whose
    message gives the install commands)."""
    check_asset_tier(tier, flag)
    if tier == "real":
        RealAssetLibrary()


def check_env_kwargs(*, layout_seed: Any, n_rooms: Any, n_objects: Any, asset_tier: Any,
                     camera_width: Any, camera_height: Any, robot_uids: Any,
                     supported_obs_modes: tuple[str, ...], base_kwargs: dict,
                     supported_reward_modes: tuple[str, ...] = BaseEnv.SUPPORTED_REWARD_MODES) -> EnvKwargs:
    """Check the env's own kwargs and the ManiSkill ones it depends on (``obs_mode``,
    ``control_mode``, ``num_envs``, ``render_mode``, ``reward_mode``, ``reconfiguration_freq``,
    camera sizes and optics of ``sensor_configs``, ``human_render_camera_configs`` and
    ``viewer_camera_configs``) in ``base_kwargs``.

    Raises :class:`EnvKwargError` on the first bad one. ``episode`` is checked by its loader
    (:class:`~mopor_maniskill.core.episode.EpisodeSpecError`, also a ``ValueError``)."""
    if asset_tier not in ASSET_TIERS:
        raise EnvKwargError("asset_tier", asset_tier, f"one of {ASSET_TIERS}")
    agent_cls = _agent_class(robot_uids)
    if agent_cls is None or not issubclass(agent_cls, MoPORBase):
        raise EnvKwargError("robot_uids", robot_uids,
                            f"{MoPORBase.uid!r} (or the uid or class of a registered MoPORBase subclass)")
    seed = None if layout_seed is None else _int_in_range("layout_seed", layout_seed, 0)
    checked = EnvKwargs(
        layout_seed=seed,
        n_rooms=_int_in_range("n_rooms", n_rooms, 1),
        n_objects=_int_in_range("n_objects", n_objects, 1, MAX_OBJECTS),
        camera_width=_int_in_range("camera_width", camera_width, 1),
        camera_height=_int_in_range("camera_height", camera_height, 1),
    )
    _check_obs_mode(base_kwargs.get("obs_mode"), supported_obs_modes)
    control_mode = base_kwargs.get("control_mode")
    if control_mode is not None and control_mode not in agent_cls.control_modes:
        raise EnvKwargError("control_mode", control_mode,
                            f"None (the agent's default, {agent_cls.control_modes[0]!r}) or one of {agent_cls.control_modes}")
    # one scene per env: every tensor the env reads and writes has a batch of one
    if base_kwargs.get("num_envs", 1) != 1:
        raise EnvKwargError("num_envs", base_kwargs["num_envs"], "1 (one scene per env; vectorise with gymnasium's AsyncVectorEnv)")
    for name in CAMERA_CONFIG_KWARGS:
        _check_camera_config(name, base_kwargs.get(name))
    freq = base_kwargs.get("reconfiguration_freq")
    if freq is not None:
        _int_in_range("reconfiguration_freq", freq, 0)
    render_mode = base_kwargs.get("render_mode")
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise EnvKwargError("render_mode", render_mode, f"None or one of {RENDER_MODES}")
    reward_mode = base_kwargs.get("reward_mode")
    if reward_mode is not None and reward_mode not in supported_reward_modes:
        raise EnvKwargError("reward_mode", reward_mode, f"None (ManiSkill's default, "
                            f"{supported_reward_modes[0]!r}) or one of {tuple(supported_reward_modes)}")
    return checked


def _positive_number(kwarg: str, value: Any, upper: float | None = None) -> float:
    allowed = "a number > 0" if upper is None else f"a number between 0 and {upper:.4g} (exclusive)"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise EnvKwargError(kwarg, value, allowed)
    if not (math.isfinite(value) and value > 0 and (upper is None or value < upper)):
        raise EnvKwargError(kwarg, value, allowed)
    return float(value)


def _check_camera_config(name: str, config: Any) -> None:
    """The sizes and optics of a ManiSkill camera-config override (``sensor_configs``,
    ``human_render_camera_configs``, ``viewer_camera_configs``): a dict of settings for every
    camera, or of per-camera-uid dicts."""
    if not config:
        return
    if not isinstance(config, dict):
        raise EnvKwargError(name, config, "a dict of camera settings (width, height, fov, near, far)")
    per_camera = [(f"{name}[{uid!r}]", c) for uid, c in config.items() if isinstance(c, dict)]
    for label, c in [(name, config), *per_camera]:
        for key in ("width", "height"):
            if key in c:
                _int_in_range(f"{label}[{key!r}]", c[key], 1)
        if "fov" in c:
            _positive_number(f"{label}['fov']", c["fov"], math.pi)
        near = _positive_number(f"{label}['near']", c["near"]) if "near" in c else None
        if "far" in c:
            far = _positive_number(f"{label}['far']", c["far"])
            if near is not None and far <= near:
                raise EnvKwargError(f"{label}['far']", c["far"], f"a number > near ({near:g})")
