"""One evaluation task end to end: generate or load the episode, build its env, run the method,
turn the outcome into a CSV row (docs/design.md, Evaluation). Never raises for a failing episode."""

from __future__ import annotations

import gc
import math
import time
from collections import OrderedDict

import gymnasium as gym
import torch

import mopor_maniskill.tasks  # noqa: F401  (the simulator: registers MoPOR-Rearrange-v1)
from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.core.episode import EpisodeSpec
from mopor_maniskill.core.metrics import eod, srn, ttl
from mopor_maniskill.core.status import EpisodeFailure

from .config import EvalConfig, config_hash
from .records import EpisodeOutcome
from .rows import EpisodeRow
from .runner import EpisodeRunner, where
from .video import FrameRecorder

__all__ = ["episode_row", "freeze_process_objects", "generated_episode", "make_env", "run_episode_task"]


def make_env(spec: EpisodeSpec, config: EvalConfig, video: bool = False):
    """The env the runner expects, for ``spec``; with ``video`` wrapped in a FrameRecorder."""
    kw = {"render_mode": "rgb_array", "human_render_camera_configs": {"width": 320, "height": 320}} if video else {}
    env = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="rgb+depth+segmentation",
                   control_mode="pd_base_pos", camera_width=config.camera, camera_height=config.camera,
                   asset_tier=config.asset_tier, **kw)
    return FrameRecorder(env) if video else env


_gc_frozen = False
_SPECS_KEPT = 8
_specs: OrderedDict[tuple[str, int, int], dict] = OrderedDict()


def generated_episode(split: str, seed: int, index: int) -> EpisodeSpec:
    """:func:`~mopor_maniskill.benchmark.generator.generate_episode`, kept for the last few
    episodes of this process: an evaluation runs each episode's methods one after the other, and
    generation is deterministic, so the second method's episode is the first one's, read back
    from its document (which round-trips exactly) rather than generated again."""
    key = (str(split), int(seed), int(index))
    if key in _specs:
        _specs.move_to_end(key)
        return EpisodeSpec.from_dict(_specs[key])
    spec = generate_episode(split, seed, index)
    _specs[key] = spec.to_dict()
    while len(_specs) > _SPECS_KEPT:
        _specs.popitem(last=False)
    return spec


def freeze_process_objects() -> None:
    """Once per process: collect, then move every object alive now (the imported modules, torch,
    the warm renderer, UODM) to the collector's permanent generation (:func:`gc.freeze`).
    ManiSkill's env build and close each run a full ``gc.collect()`` to release the old scene;
    over the half a million objects of an evaluation process that took 0.3 s each, two per
    episode. Frozen objects are never examined again, so those collections only walk what the
    episodes made; nothing an episode computes depends on when the collector runs."""
    global _gc_frozen
    if not _gc_frozen:
        gc.collect()
        gc.freeze()
        _gc_frozen = True


def run_episode_task(task) -> EpisodeRow:
    """:func:`mopor_maniskill.eval.task.run_task`'s body (``task``: an
    :class:`~mopor_maniskill.eval.task.EvalTask`): never raises for a failing episode."""
    torch.set_num_threads(max(1, task.config.torch_threads))
    freeze_process_objects()
    t0 = time.perf_counter()
    spec = None
    out = EpisodeOutcome()
    env = None
    try:
        if task.episode is not None:
            spec = EpisodeSpec.from_dict(task.episode)
        else:
            spec = generated_episode(task.split, task.seed, task.index)
        video = bool(task.config.video_dir)
        env = make_env(spec, task.config, video)
        env.reset()
        out = EpisodeRunner(env, task.method, task.config, seed=task.seed * 1000 + task.index).run()
        if video:
            env.write(task.config.video_dir, f"{spec.episode_id}_{task.method}")
    except Exception as exc:  # noqa: BLE001  (an env that fails to build or reset: a recorded failure too)
        out.fail(EpisodeFailure.ENV_FAILED, f"{type(exc).__name__}: {exc} | {where(exc)}")
        out.success = False
    finally:
        if env is not None:
            env.close()
    return episode_row(task, spec, out, time.perf_counter() - t0)


def episode_row(task, spec: EpisodeSpec | None, out: EpisodeOutcome, wall_s: float) -> EpisodeRow:
    """The ``episodes.csv`` row of an outcome of ``task`` on ``spec`` (None: generation failed)."""
    tags = spec.tags if spec is not None else None
    n = len(spec.objects) if spec is not None else 0
    return EpisodeRow(
        episode_id=spec.episode_id if spec is not None else "", split=task.split, method=task.method,
        seed=int(task.seed), episode_index=int(task.index), n_objects=n,
        n_visible=tags.n_visible if tags else 0, n_po=tags.n_po if tags else 0, n_fo=tags.n_fo if tags else 0,
        n_swap_pairs=tags.n_swap_pairs if tags else 0, success=bool(out.success), n_steps=out.n_steps,
        n_search_attempts=out.n_search_attempts, n_unseen_found=out.n_unseen_found,
        srn=srn(out.success, n, out.n_steps), eod=eod(out.n_unseen_start, out.n_search_attempts),
        ttl_m=ttl(out.success, out.traversal_m), traversal_m=out.traversal_m, oracle_ttl_m=math.nan,
        exploration_m=out.exploration_m, perception_s=out.perception_s, planning_s=out.planning_s,
        skills_s=out.skills_s, wall_s=float(wall_s), error=out.error,
        config_hash=config_hash(task.config), git_sha=task.git_sha)
