"""The learned memory's cost as its tracks pile up: views added, the memory read after each.

    .venv/bin/python benchmarks/learned_memory_speed.py [--views 400] [--objects 40] [--false 6] [--read-every 10]

A synthetic phase, no simulator: ``--objects`` objects on a 10 m x 10 m floor, 30 receptacles;
each view detects 8 of the objects (jittered clouds of 150 points) and ``--false`` false
detections at random places (they open tracks that ground to nothing, as a weak segmenter's
do), plus 3 receptacles. After every view the exploration's view planner reads the rough
boxes (``rough_boxes()``); every ``--read-every`` views the memory is read in full
(``objects()``: the runner's ``observe`` after a skill: fused boxes, outlier removal and
clustering of the tracks that took new points). Grounding is
:class:`~mopor_maniskill.skills.grounding.PositionGrounder` on a stand-in env. Prints the
seconds spent adding and reading per 100 views and the tracks: the cost per view should stay
flat as the (mostly false) tracks accumulate (docs/design.md, "Learned perception").
Target: add + rough read under 10 ms a view on one core at 400 views.
"""

from __future__ import annotations

import argparse
import time
from types import SimpleNamespace

import numpy as np

from mopor_maniskill.core.episode import Pose2D
from mopor_maniskill.perception import PerceptionConfig
from mopor_maniskill.perception.classes import OBJECT_CLASSES, RECEPTACLE_CLASSES
from mopor_maniskill.perception.detect import Detection
from mopor_maniskill.perception.tracks import LearnedMemory
from mopor_maniskill.skills.grounding import PositionGrounder


def stand_in_env(rng: np.random.Generator, n_objects: int, n_receptacles: int = 30):
    """An object with ``unwrapped`` as PositionGrounder reads it."""
    pos = {f"o{i}": np.array([*rng.uniform(0, 10, 2), 0.8]) for i in range(n_objects)}
    size = {k: tuple(rng.uniform(0.05, 0.3, 3)) for k in pos}
    yaw = {k: float(rng.uniform(-np.pi, np.pi)) for k in pos}
    recs = [SimpleNamespace(id=f"r{j}", room="room", pose=Pose2D(*rng.uniform(0, 10, 2), float(rng.uniform(0, 3))),
                            size=(1.0, 0.5, 0.8)) for j in range(n_receptacles)]
    quat = {k: SimpleNamespace(pose=SimpleNamespace(q=np.array([np.cos(y / 2), 0, 0, np.sin(y / 2)]))) for k, y in yaw.items()}
    spec = SimpleNamespace(object=lambda oid: SimpleNamespace(size=size[oid]), receptacles=recs)
    u = SimpleNamespace(episode_spec=spec, object_positions=lambda: dict(pos),
                        scene_builder=SimpleNamespace(objects={k: SimpleNamespace(_objs=[q]) for k, q in quat.items()}))
    return SimpleNamespace(unwrapped=u), pos, recs


def cloud(rng, center, half, n=150) -> np.ndarray:
    return (np.asarray(center) + rng.uniform(-half, half, (n, 3))).astype(np.float32)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--views", type=int, default=400)
    ap.add_argument("--objects", type=int, default=40)
    ap.add_argument("--false", type=int, default=6)
    ap.add_argument("--read-every", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    env, pos, recs = stand_in_env(rng, a.objects)
    labels = {k: OBJECT_CLASSES[i % len(OBJECT_CLASSES)] for i, k in enumerate(pos)}
    mem = LearnedMemory(PerceptionConfig(mode="learned"), grounder=PositionGrounder(env))
    t_add = t_rough = t_read = 0.0
    keys = list(pos)
    for v in range(a.views):
        dets = []
        for k in rng.choice(keys, size=min(8, len(keys)), replace=False):
            dets.append(Detection("object", "", labels[k], "", 150, points=cloud(rng, pos[k], 0.04), viewpoint=(0, 0, 1)))
        for _ in range(a.false):
            lab = OBJECT_CLASSES[int(rng.integers(len(OBJECT_CLASSES)))]
            dets.append(Detection("object", "", lab, "", 40, points=cloud(rng, [*rng.uniform(0, 10, 2), 1.0], 0.03, 40)))
        for j in rng.choice(len(recs), size=3, replace=False):
            r = recs[int(j)]
            dets.append(Detection("receptacle", "", RECEPTACLE_CLASSES[int(j) % len(RECEPTACLE_CLASSES)], "", 400,
                                  points=cloud(rng, [r.pose.x, r.pose.y, 0.4], 0.3, 400)))
        t = time.perf_counter()
        mem.add(dets)
        t_add += time.perf_counter() - t
        t = time.perf_counter()
        rough = getattr(mem, "rough_boxes", None)  # as the exploration reads it (older memories: objects())
        rough() if rough is not None else mem.objects()
        t_rough += time.perf_counter() - t
        if (v + 1) % a.read_every == 0:
            t = time.perf_counter()
            mem.objects()
            t_read += time.perf_counter() - t
        if (v + 1) % 100 == 0:
            print(f"{v + 1} views: {len(mem._tracks)} tracks; add {t_add:.1f} s, rough reads {t_rough:.1f} s, "
                  f"full reads {t_read:.1f} s in all", flush=True)
    n_full = max(1, a.views // a.read_every)
    print(f"per view: add {t_add / a.views * 1000:.1f} ms, rough read {t_rough / a.views * 1000:.1f} ms; "
          f"per full read {t_read / n_full * 1000:.0f} ms; {len(mem.objects())} objects grounded, "
          f"{mem.ungrounded['object']} tracks ungrounded")


if __name__ == "__main__":
    main()
