"""The learned mode's memory: detections without ids associated across views into tracks, and
tracks grounded to the simulator's ids as they are seen.

Association (:meth:`LearnedMemory.add`): a detection joins the track of its kind whose majority
label is the detection's label and whose box (the union of its detections' robust boxes: the
10th to 90th percentile of their points per axis) lies within ``object_gap_m`` /
``receptacle_gap_m`` of the detection's robust box, the closest one; else it opens a new track.
In one frame an object track takes at most one detection (two apples side by side stay two).

Grounding (the one step that maps perception to the simulator; see
docs/design.md, "Learned perception"): the skills act on simulator ids (pick, place, the
scorer), so each detection's robust box is handed, when it arrives, to a ``grounder`` (from the
skills layer) that returns the id of the simulator object or receptacle at that place at that
moment, by position only, or None; all detections of a kind in one frame in one call. A track
grounds to the id most of its detections grounded to (ties: the first name); a track none of
whose detections grounded to anything is a false detection: left out of every read and counted
in :attr:`LearnedMemory.ungrounded`. Grounding when seen, not when read, matters for what moves
with an articulated part: an object seen in an open drawer is where the drawer held it, and
after the drawer closes nothing is at that place any more. Tracks that ground to one id are one
entry: a receptacle's points are pooled, an object's box is its largest track's (the others
are mostly the network's fringes touching it), and the label is the majority vote over all their
views (for objects weighted by points; a view labelled wrongly opens its own track, and the vote
undoes it). Labels always come from the network, never from the simulator. Without a grounder
the entries keep their track ids (``object#3``).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping
from typing import Protocol

import numpy as np

from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.core.world_model import ObjectEntry, ReceptacleEntry

from .detect import Detection, PerceptionConfig
from .fusion import box_from_points, clean_points

__all__ = ["Grounder", "LearnedMemory"]


class Grounder(Protocol):
    """Maps a perceived box of ``kind`` ('object' / 'receptacle') to (simulator id, room id),
    or None when nothing of that kind is there."""

    def __call__(self, kind: str, box: Box3D) -> tuple[str, str] | None: ...


def _ground_all(grounder: Grounder, kind: str, boxes: list[Box3D]) -> list[tuple[str, str] | None]:
    """Every box of one frame grounded at once (a grounder with ``ground_all`` reads the scene
    once per call; any other is asked box by box: the same answers)."""
    many = getattr(grounder, "ground_all", None)
    return list(many(kind, boxes)) if many is not None else [grounder(kind, b) for b in boxes]


def _robust_box(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if len(points) < 10:
        return points.min(0), points.max(0)
    lo, hi = np.percentile(points, [10, 90], axis=0)
    return lo, hi


def _gap(lo_a, hi_a, lo_b, hi_b) -> float:
    return float(np.linalg.norm(np.maximum(0.0, np.maximum(lo_a - hi_b, lo_b - hi_a))))


class _Track:
    def __init__(self, tid: str, kind: str):
        self.id, self.kind = tid, kind
        self.labels: Counter = Counter()
        self.label_points: Counter = Counter()  # per label, the points of the detections that gave it
        self.seen_points = 0  # points of all its detections (before any thinning)
        self.label = ""  # the majority label (ties: the first name), updated with each detection
        self.points: list[np.ndarray] = []
        self.n_points = 0
        self.lo = self.hi = None
        self.views = 0
        self.version = 0  # bumped whenever points arrive (keys the fused boxes of groups)
        self.view_sum = np.zeros(4)
        self.box: Box3D | None = None  # fused box, cached until new points arrive
        self.rough: Box3D | None = None  # the box of (lo, hi), cached likewise
        self.grounds: Counter = Counter()  # simulator ids its detections grounded to, when seen
        self.grounded: tuple[str, str] | None = None  # the majority of ``grounds`` (id, room)
        self._rooms: dict[str, str] = {}

    def ground(self, g: tuple[str, str] | None) -> None:
        if g is None:
            return
        self.grounds[g[0]] += 1
        self._rooms[g[0]] = g[1]
        gid = _majority(self.grounds)
        self.grounded = (gid, self._rooms[gid])

    def vote(self, label: str) -> None:
        self.labels[label] += 1
        self.label = _majority(self.labels)


def _majority(labels: Counter) -> str:
    return min(labels.items(), key=lambda kv: (-kv[1], kv[0]))[0]


class LearnedMemory:
    """Fuses learned-mode detections of one phase; the same reading interface as
    :class:`~.fusion.SceneMemory` (``add``, ``forget``, ``seen``, ``objects``, ``receptacles``,
    ``rough_boxes``). Detections are grounded as they arrive (one grounder call per kind and
    frame); fused boxes are cached per track and per group of tracks until new points arrive."""

    def __init__(self, config: PerceptionConfig, articulated: Iterable[str] = (),
                 room_names: Mapping[str, str] | None = None, grounder: Grounder | None = None):
        self.config = config
        self.articulated = set(articulated)
        self.room_names = dict(room_names or {})
        self.grounder = grounder
        self._tracks: list[_Track] = []
        self._by_label: dict[tuple[str, str], list[_Track]] = {}  # (kind, majority label) -> tracks, in order
        self._group_boxes: dict[tuple, Box3D] = {}  # fused boxes of multi-track groups, by (id, version)s
        self._next = {"object": 0, "receptacle": 0}
        self._rng = np.random.default_rng(config.seed + 7919)
        self.n_frames = 0
        self.ungrounded: dict[str, int] = {"object": 0, "receptacle": 0}
        """Per kind, the tracks left out at its last read because none of their detections was
        anything's place when seen."""

    # ------------------------------------------------------------------ association
    def _index(self) -> None:
        self._by_label = {}
        for t in self._tracks:
            self._by_label.setdefault((t.kind, t.label), []).append(t)

    def add(self, detections: Iterable[Detection]) -> None:
        self.n_frames += 1
        taken: set[int] = set()
        to_ground: dict[str, list[tuple[_Track, Box3D]]] = {"object": [], "receptacle": []}
        for d in detections:
            if d.points is None or len(d.points) == 0 or d.kind not in self._next:
                continue
            pts = np.asarray(d.points, dtype=np.float32)
            lo, hi = _robust_box(pts)
            gap_m = self.config.object_gap_m if d.kind == "object" else self.config.receptacle_gap_m
            best, best_gap = None, gap_m
            for t in self._by_label.get((d.kind, d.label), ()):  # in track order: ties go to the later one
                if d.kind == "object" and id(t) in taken:
                    continue
                g = _gap(lo, hi, t.lo, t.hi)
                if g <= best_gap:
                    best, best_gap = t, g
            new = best is None
            if new:
                best = _Track(f"{d.kind}#{self._next[d.kind]}", d.kind)
                self._next[d.kind] += 1
                self._tracks.append(best)
                best.lo, best.hi = lo, hi
            t = best
            taken.add(id(t))
            t.lo, t.hi = np.minimum(t.lo, lo), np.maximum(t.hi, hi)
            before = t.label
            t.vote(d.label)
            t.label_points[d.label] += len(pts)
            t.seen_points += len(pts)
            if new:  # the last track: the end of its label's list
                self._by_label.setdefault((t.kind, t.label), []).append(t)
            elif t.label != before:  # a track changing its majority label: re-sort the lists
                self._index()
            t.views += 1
            to_ground[t.kind].append((t, box_from_points(np.stack([lo, hi]))))
            t.points.append(pts)
            t.n_points += len(pts)
            t.version += 1
            t.box = t.rough = None
            if d.viewpoint is not None:
                t.view_sum[:3] += len(pts) * np.asarray(d.viewpoint, dtype=np.float64)
                t.view_sum[3] += len(pts)
            if t.n_points > 2 * self.config.max_points_per_instance:
                allp = np.concatenate(t.points)
                keep = self._rng.choice(len(allp), self.config.max_points_per_instance, replace=False)
                t.points, t.n_points = [allp[keep]], len(keep)
        if self.grounder is not None:
            for kind, pairs in to_ground.items():
                if pairs:
                    for (t, _box), g in zip(pairs, _ground_all(self.grounder, kind, [b for _t, b in pairs])):
                        t.ground(g)

    def forget(self, kind: str, instance_id: str) -> None:
        """Drop the tracks of one instance: those grounded to ``instance_id``, or whose track id it
        is (an object the agent just moved)."""
        gone = {id(t) for t in self._tracks if t.kind == kind and
                (t.id == instance_id or (t.grounded is not None and t.grounded[0] == instance_id))}
        self._tracks = [t for t in self._tracks if id(t) not in gone]
        self._index()

    # ------------------------------------------------------------------ reading
    @staticmethod
    def _rough(t: _Track) -> Box3D:
        if t.rough is None:
            t.rough = box_from_points(np.stack([t.lo, t.hi]))
        return t.rough

    def _box(self, t: _Track) -> Box3D:
        if t.box is None:
            t.box = box_from_points(clean_points(np.concatenate(t.points), self.config))
        return t.box

    def _groups(self, kind: str) -> dict[str, tuple[list[_Track], str]]:
        groups: dict[str, tuple[list[_Track], str]] = {}
        lost = 0
        for t in self._tracks:
            if t.kind != kind:
                continue
            g = (t.id, "") if self.grounder is None else t.grounded
            if g is None:
                lost += 1
                continue
            groups.setdefault(g[0], ([], g[1]))[0].append(t)
        self.ungrounded[kind] = lost
        return groups

    def _group_box(self, tracks: list[_Track]) -> Box3D:
        if len(tracks) == 1:
            return self._box(tracks[0])
        key = tuple((t.id, t.version) for t in tracks)
        box = self._group_boxes.get(key)
        if box is None:
            if len(self._group_boxes) > 4 * max(16, len(self._tracks)):  # stale versions
                self._group_boxes.clear()
            box = self._group_boxes[key] = box_from_points(
                clean_points(np.concatenate([p for t in tracks for p in t.points]), self.config))
        return box

    def _fused(self, tracks: list[_Track]) -> tuple[Box3D, str, int, tuple[float, float, float] | None]:
        """An entry from the tracks grounded to one id. A receptacle pools them all (seen from
        several sides, its tracks are its parts). An object takes its box and viewpoint from its
        largest track alone (most points seen) and its label by points, not views: the other
        tracks of an object are mostly the network's fringes (its label bled onto the shelf or
        the panel behind, a neighbour's pixels joined) that ground to the object because they
        touch it; pooled, they moved a fused object box 5-25 cm (a shampoo bottle on a shelf,
        a milk carton on a counter)."""
        labels: Counter = Counter()
        for t in tracks:
            labels.update(t.label_points if tracks[0].kind == "object" else t.labels)
        label = _majority(labels)
        views = sum(t.views for t in tracks)
        if tracks[0].kind == "object":
            main = max(tracks, key=lambda t: t.seen_points)  # ties: the first track
            tracks = [main]
        box = self._group_box(tracks)
        acc = sum((t.view_sum for t in tracks), np.zeros(4))
        view = tuple(float(v) for v in acc[:3] / acc[3]) if acc[3] > 0 else None
        return box, label, views, view

    def rough_boxes(self, kind: str = "object") -> list[Box3D]:
        """A box per track of ``kind`` that grounds to something, cheaply: the union of its
        detections' robust boxes (no outlier removal, no clustering), for planning the next
        views while the views come in (as :meth:`.fusion.SceneMemory.rough_boxes`); tracks
        that ground to nothing (false detections) are left out."""
        return [self._rough(t) for t in self._tracks
                if t.kind == kind and (self.grounder is None or t.grounded is not None)]

    def seen(self, kind: str) -> set[str]:
        return set(self._groups(kind))

    def objects(self) -> tuple[ObjectEntry, ...]:
        """``O``: one entry per grounded object (labels from the network)."""
        out = []
        for gid, (tracks, _room) in sorted(self._groups("object").items()):
            box, label, views, view = self._fused(tracks)
            out.append(ObjectEntry(gid, label, box.center, box, views, viewpoint=view))
        return tuple(out)

    def receptacles(self) -> tuple[ReceptacleEntry, ...]:
        """``R``: one entry per grounded receptacle, labelled ``room|category``."""
        out = []
        for gid, (tracks, room) in sorted(self._groups("receptacle").items()):
            box, cat, _views, _view = self._fused(tracks)
            art = gid in self.articulated or cat in self.articulated
            out.append(ReceptacleEntry(gid, self.room_names.get(room, room), cat, box.center, box, art))
        return tuple(out)
