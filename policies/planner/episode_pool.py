"""Training MDPs from generated benchmark episodes: the search the planner faces at run time.

Each episode comes from the benchmark generator (:func:`mopor_maniskill.benchmark.generator.
generate_episode`) at a base seed of :data:`MIN_TRAIN_EPISODE_SEED` or more, disjoint from every
evaluation seed (those in use are 0, 7, 53, 101 and 300-320; fresh ones are picked in
1000-4999). Its MDP (:func:`.episode_mdp.mdp_from_episode`) has the apartment's geodesic travel
distances, the collision resolver's buffers and, for every unseen object, the candidate list the
``uodm`` search strategy gives at run time: every receptacle, ranked by the shipped UODM's score
for the object's label, the object's own goal receptacle last.

Generating an episode takes 2-12 s, so the specs and rankings are cached as JSON in
``cache_dir`` (one file per episode, written atomically; a file that cannot be read is
regenerated).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mopor_maniskill.core.output_paths import atomic_write_with

from .episode_mdp import mdp_from_episode
from .mdp import RearrangementMDP

MIN_TRAIN_EPISODE_SEED = 5000
"""Training episodes come from generator base seeds at or above this (evaluation seeds lie below)."""

DEFAULT_POOL_SPLITS = ("multi-10-po", "multi-10-fo", "multi-20-po", "multi-20-fo", "multi-40-po")
"""The splits training episodes are drawn from by default."""


@dataclass(frozen=True)
class PoolEpisode:
    """One generated episode and the UODM candidate lists of its unseen objects."""

    split: str
    seed: int
    index: int
    spec_json: str
    candidates: dict[str, list[str]]


def uodm_candidates(spec, model) -> dict[str, list[str]]:
    """Per unseen object of ``spec``: every receptacle by ``model``'s score for its label, best
    first, its own goal receptacle last (as :class:`mopor_maniskill.eval.searchers.UODMSearch`
    lists them before any search)."""
    from mopor_maniskill.policies.uodm import ReceptacleCandidate

    unseen = [o for o in spec.objects if o.observability != "visible"]
    if not unseen:
        return {}
    room_type = {r.id: r.type for r in spec.layout.rooms}
    cands = [ReceptacleCandidate(room_type.get(r.room, r.room), r.category, r.id) for r in spec.receptacles]
    labels = sorted({o.category for o in unseen})
    ranked = dict(zip(labels, model.rank_receptacles_batch(labels, cands)))
    out = {}
    for o in unseen:
        ids = [rid for rid, _ in ranked[o.category]]
        out[o.id] = sorted(ids, key=lambda rid, g=o.goal.receptacle_id: rid == g)
    return out


def _cache_file(cache_dir: Path, split: str, seed: int, index: int) -> Path:
    from mopor_maniskill.benchmark.generator import GENERATOR_VERSION

    tag = GENERATOR_VERSION.replace("/", "-")
    return Path(cache_dir) / f"{tag}_{split}_{seed}_{index}.json"


def load_pool_episode(split: str, seed: int, index: int, cache_dir: Path | None = None,
                      model=None) -> PoolEpisode:
    """Episode ``index`` of ``split`` at base ``seed`` with its UODM rankings (from the cache when
    it holds them)."""
    if seed < MIN_TRAIN_EPISODE_SEED:
        raise ValueError(f"training episode seed {seed} < {MIN_TRAIN_EPISODE_SEED}: evaluation seeds live there")
    path = _cache_file(cache_dir, split, seed, index) if cache_dir is not None else None
    if path is not None and path.is_file():
        try:
            d = json.loads(path.read_text())
            return PoolEpisode(split, seed, index, d["spec"], {k: list(v) for k, v in d["candidates"].items()})
        except (OSError, ValueError, KeyError):
            pass  # unreadable: regenerate it
    from mopor_maniskill.benchmark.generator import generate_episode

    if model is None:
        from mopor_maniskill.policies.uodm import UODM

        model = UODM.load()
    spec = generate_episode(split, seed, index)
    ep = PoolEpisode(split, seed, index, spec.to_json(indent=None), uodm_candidates(spec, model))
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps({"spec": ep.spec_json, "candidates": ep.candidates})
        atomic_write_with(path, lambda tmp: Path(tmp).write_text(text))
    return ep


class TableMetric:
    """``base``'s distances memoised in one growing all-pairs table: a training MDP asks for the
    same few dozen points (objects, goals, receptacles, buffers) thousands of times. A pair the
    base metric calls unreachable (``inf``: e.g. a buffer on a surface whose floor cell the
    inflated grid closes off) is priced by its straight-line distance, so that no feature of a
    training state is infinite."""

    def __init__(self, base):
        self.base = base
        self._index: dict[tuple[float, float], int] = {}
        self._points = np.zeros((0, 2))
        self._table = np.zeros((0, 0))

    def _ids(self, pts: np.ndarray) -> np.ndarray:
        keys = [(float(x), float(y)) for x, y in pts]
        new = list(dict.fromkeys(k for k in keys if k not in self._index))
        if new:
            new_pts = np.array(new, dtype=np.float64).reshape(-1, 2)
            every = np.concatenate([self._points, new_pts])
            rows = np.asarray(self.base.pairwise(new_pts, every), dtype=np.float64)
            straight = np.hypot(new_pts[:, None, 0] - every[None, :, 0], new_pts[:, None, 1] - every[None, :, 1])
            rows = np.where(np.isfinite(rows), rows, straight)
            n0, n1 = len(self._points), len(every)
            table = np.zeros((n1, n1))
            table[:n0, :n0] = self._table
            table[n0:, :] = rows
            table[:, n0:] = rows.T
            self._table, self._points = table, every
            for k, key in enumerate(new):
                self._index[key] = n0 + k
        return np.array([self._index[k] for k in keys], dtype=np.int64)

    def __call__(self, p, q) -> float:
        return float(self.pairwise(np.asarray([p], dtype=np.float64), np.asarray([q], dtype=np.float64))[0, 0])

    def pairwise(self, a, b) -> np.ndarray:
        a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
        if not len(a) or not len(b):
            return np.zeros((len(a), len(b)))
        ia, ib = self._ids(a), self._ids(b)  # may grow the table: index it only after
        return self._table[np.ix_(ia, ib)]


def pool_mdp(ep: PoolEpisode) -> RearrangementMDP:
    """The planning MDP of a pool episode: travel as the run-time planner measures it, geodesics
    on its floor map between stand points (:class:`~mopor_maniskill.core.stand_points.
    StandPointMetric`, memoised, see :class:`TableMetric`), CEM buffers, the UODM candidate lists."""
    from mopor_maniskill.core.episode import EpisodeSpec
    from mopor_maniskill.core.navgrid import M2D, GeodesicDistance
    from mopor_maniskill.core.stand_points import StandPointMetric

    spec = EpisodeSpec.from_json(ep.spec_json, source=f"{ep.split}/{ep.seed}/{ep.index}")
    grid = M2D.from_episode(spec)
    metric = TableMetric(StandPointMetric.from_spec(spec, grid.geodesics, GeodesicDistance(grid)))
    return mdp_from_episode(spec, metric, candidates=ep.candidates, seed=ep.index)


def episode_pool(splits: Sequence[str], seed: int, per_split: int | Sequence[int], cache_dir: Path | None = None,
                 log: Callable[[str], None] = print) -> list[RearrangementMDP]:
    """``per_split`` episodes (indices 0 ..; one count for all splits or one per split) of each
    split at base ``seed``, as MDPs, in split order."""
    counts = [int(per_split)] * len(splits) if isinstance(per_split, int) else [int(c) for c in per_split]
    if len(counts) != len(splits):
        raise ValueError(f"{len(counts)} episode counts for {len(splits)} splits")
    model = None
    out = []
    for split, count in zip(splits, counts):
        for i in range(count):
            path = _cache_file(cache_dir, split, seed, i) if cache_dir is not None else None
            if model is None and (path is None or not path.is_file()):
                from mopor_maniskill.policies.uodm import UODM

                model = UODM.load()
            out.append(pool_mdp(load_pool_episode(split, seed, i, cache_dir, model)))
        log(f"episode pool {split} seed={seed} episodes={count} (total {len(out)})")
    return out
