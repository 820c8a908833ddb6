"""How learned perception's instances cover the objects of held-out frames, per instance rule.

    .venv/bin/python benchmarks/instance_coverage.py --data FOLDER [FOLDER ...] [--weights W] [--frames 800]

Frames from ``mopor perception data`` (one ``.npz`` per episode: rgb, depth, label, instance,
camera). For every object instance of at least ``--min-pixels`` pixels in a frame, with the
segmenter's reading of that frame and the instance rule of ``detect.split_instances``:

- **covered**: one detection holds at least half of its pixels;
- **merged**: that detection also holds at least 30% of another object's pixels;
- **label right**: that detection's label is the object's category;

for the rules ``class`` (pixels whose most probable class has ``min_confidence``) and
``kind-class`` (pixels whose most probable kind has it, by the most probable class of that
kind: learned perception's default), and, as a bound on what grouping can do, ``kind`` (pixels
of a confident kind joined whatever their class, labelled by their summed probabilities).
docs/design.md, "Learned perception", quotes its figures.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from mopor_maniskill.perception import PerceptionConfig
from mopor_maniskill.perception.classes import N_CLASSES, class_kind
from mopor_maniskill.perception.detect import _class_kinds, _components, kind_classes
from mopor_maniskill.perception.frames import CameraFrame
from mopor_maniskill.perception.segnet import load_segnet, segment

RULES = ("class", "kind-class", "kind")


def _rule_map(seg, rule: str, min_confidence: float) -> tuple[np.ndarray, np.ndarray]:
    kind_of = _class_kinds(N_CLASSES, class_kind)
    if rule == "class":
        return seg.classes, (seg.classes > 0) & (seg.confidence >= min_confidence) & (kind_of[seg.classes] > 0)
    if rule == "kind":
        return seg.kinds, (seg.kinds > 0) & (seg.kind_confidence >= min_confidence)
    key = kind_classes(seg.kinds, seg.logits, seg.kind_confidence, min_confidence)
    return key, key > 0


def score(folders, weights, max_frames: int, min_pixels: int, config: PerceptionConfig) -> dict[str, dict[str, int]]:
    """Counts per rule: instances, covered, merged, label right."""
    torch.set_num_threads(1)
    net = load_segnet(weights)
    kind_of = _class_kinds(N_CLASSES, class_kind)
    counts = {r: {"instances": 0, "covered": 0, "merged": 0, "label_right": 0} for r in RULES}
    n = 0
    for folder in folders:
        for f in sorted(Path(folder).glob("*.npz")):
            with np.load(f) as d:
                rgb, depth, label, inst = d["rgb"], d["depth"], d["label"], d["instance"]
                intr, extr = d["intrinsic"], d["extrinsic"]
            for i in range(len(label)):
                if max_frames and n >= max_frames:
                    return counts
                n += 1
                h, w = label.shape[1:]
                frame = CameraFrame(depth[i].astype(np.float32), np.zeros((h, w), int), intr[i], extr[i], rgb[i])
                seg = segment(net, frame)
                lab, ins = label[i].reshape(-1), inst[i].reshape(-1)
                objects = {}
                for code in np.unique(ins):
                    m = ins == code
                    if code and kind_of[np.bincount(lab[m]).argmax()] == 1:
                        objects[int(code)] = m
                for rule in RULES:
                    key, valid = _rule_map(seg, rule, config.min_confidence)
                    comp_img = np.full(h * w, -1)
                    parts = _components(frame, key, valid, config)
                    if parts is not None:
                        idx, comp, big, _world, _first = parts
                        ok = np.isin(comp, big)
                        comp_img[idx[ok]] = comp[ok]
                    c = counts[rule]
                    for code, m in objects.items():
                        if m.sum() < min_pixels:
                            continue
                        true = np.bincount(lab[m]).argmax()
                        c["instances"] += 1
                        hit = comp_img[m]
                        hit = hit[hit >= 0]
                        if len(hit) == 0:
                            continue
                        det = comp_img == np.bincount(hit).argmax()
                        if (det & m).sum() < 0.5 * m.sum():
                            continue
                        c["covered"] += 1
                        c["merged"] += any((det & o).sum() >= 0.3 * o.sum() for k, o in objects.items() if k != code)
                        if rule == "kind":
                            lg = seg.logits[det.reshape(-1)]
                            s = np.exp(lg - lg.max(1, keepdims=True))
                            s = (s / s.sum(1, keepdims=True)).sum(0)
                            guess = int(np.argmax(np.where(kind_of == 1, s, -1.0)))
                        else:
                            guess = int(np.bincount(key.reshape(-1)[det]).argmax())
                        c["label_right"] += int(guess == true)
    return counts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", nargs="+", required=True, help="folders of held-out frames")
    ap.add_argument("--weights", default=None, help="segmenter weights (default: the shipped ones)")
    ap.add_argument("--frames", type=int, default=800, help="frames to score (0: all)")
    ap.add_argument("--min-pixels", type=int, default=20, help="smallest object instance scored")
    args = ap.parse_args()
    counts = score(args.data, args.weights, args.frames, args.min_pixels, PerceptionConfig(mode="learned"))
    print(f"object instances of at least {args.min_pixels} px, {', '.join(args.data)}, weights {args.weights or 'shipped'}")
    print(f"{'rule':<11} {'instances':>9} {'covered':>8} {'merged':>7} {'label right':>11}")
    for rule, c in counts.items():
        n = max(c["instances"], 1)
        print(f"{rule:<11} {c['instances']:>9} {c['covered'] / n:>8.3f} {c['merged'] / n:>7.3f} {c['label_right'] / n:>11.3f}")


if __name__ == "__main__":
    main()
