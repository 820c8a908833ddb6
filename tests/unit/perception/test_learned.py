"""Learned perception on synthetic frames: instances from class masks and depth, labels from the
network (never the segment table), association across views and grounding by position."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import torch

from mopor_maniskill.core.boxes import Box3D
from mopor_maniskill.perception import CameraFrame, PerceptionConfig, detect
from mopor_maniskill.perception.classes import (
    CLASS_NAMES,
    N_CLASSES,
    class_index,
    class_kind,
    label_map,
)
from mopor_maniskill.perception.detect import Detection, split_instances
from mopor_maniskill.perception.segnet import SegNet, load_segnet, segment
from mopor_maniskill.perception.segnet_train import class_weights, save_weights
from mopor_maniskill.perception.tracks import LearnedMemory

H = W = 64
K = np.array([[64.0, 0, 32], [0, 64.0, 32], [0, 0, 1]])
E = np.concatenate([np.eye(3), np.zeros((3, 1))], 1)  # world = camera frame (z forward)
APPLE = class_index("object", "apple")


def frame(depth: np.ndarray, seg: np.ndarray | None = None, rgb: np.ndarray | None = None) -> CameraFrame:
    seg = np.zeros((H, W), int) if seg is None else seg
    rgb = np.full((H, W, 3), 128, np.uint8) if rgb is None else rgb
    return CameraFrame(depth, seg, K, E, rgb)


def test_class_table_orders_background_objects_receptacles():
    assert CLASS_NAMES[0] == "background" and N_CLASSES == len(set(CLASS_NAMES))
    assert class_kind(APPLE) == "object"
    assert class_kind(class_index("receptacle", "fridge")) == "receptacle"
    assert class_index("wall", "wall") == 0 and class_index("object", "no_such_thing") == 0
    table = {3: SimpleNamespace(kind="object", id="apple_0", category="apple", room="k"),
             4: SimpleNamespace(kind="wall", id="w", category="wall", room="k")}
    seg = np.array([[0, 3], [4, 9]])
    assert label_map(seg, table).tolist() == [[0, APPLE], [0, 0]]


def test_two_objects_of_one_category_are_two_instances():
    depth = np.full((H, W), 3.0)
    classes = np.zeros((H, W), int)
    classes[30:36, 10:16] = APPLE  # two apples 2 m away, ~0.6 m apart
    classes[30:36, 40:46] = APPLE
    depth[classes == APPLE] = 2.0
    dets = split_instances(frame(depth), classes, PerceptionConfig(mode="learned"))
    assert [(d.kind, d.label) for d in dets] == [("object", "apple")] * 2
    xs = sorted(float(d.points[:, 0].mean()) for d in dets)
    assert xs[1] - xs[0] > 0.5


def test_touching_masks_at_different_depths_are_split():
    depth = np.full((H, W), 4.0)
    classes = np.zeros((H, W), int)
    classes[30:36, 20:32] = APPLE
    depth[30:36, 20:26] = 1.5  # one in front, one 1 m behind it, adjacent in the image
    depth[30:36, 26:32] = 2.5
    dets = split_instances(frame(depth), classes, PerceptionConfig(mode="learned"))
    assert len(dets) == 2


def test_a_one_pixel_gap_does_not_part_an_instance_but_a_wide_one_does():
    depth = np.full((H, W), 3.0)
    classes = np.zeros((H, W), int)
    classes[30:36, 10:16] = APPLE
    classes[30:36, 17:23] = APPLE  # one column of background between: one apple, a thin occluder
    classes[30:36, 40:46] = APPLE  # far off in the image: another
    depth[classes == APPLE] = 2.0
    dets = split_instances(frame(depth), classes, PerceptionConfig(mode="learned"))
    assert sorted(d.pixels for d in dets) == [36, 72]


def test_an_object_the_network_is_unsure_of_between_categories_is_still_detected():
    from mopor_maniskill.perception.detect import kind_classes

    depth = np.full((H, W), 3.0)
    depth[30:36, 10:22] = 2.0
    probs = np.zeros((H, W, N_CLASSES), np.float32)
    probs[..., 0] = 1.0  # background
    orange, lemon = class_index("object", "orange"), class_index("object", "lemon")
    probs[30:36, 10:22] = 0.0
    probs[30:36, 10:22, 0] = 0.2
    probs[30:36, 10:22, APPLE] = 0.35  # apple, orange, lemon: no class reaches 0.4, the object kind 0.8
    probs[30:36, 10:22, orange] = 0.3
    probs[30:36, 10:22, lemon] = 0.15
    classes, confidence = probs.argmax(2), probs.max(2)
    assert split_instances(frame(depth), classes, PerceptionConfig(mode="learned"), confidence) == []
    kinds = np.where(probs[..., 1:80].sum(2) > probs[..., 0], 1, 0)
    kconf = np.maximum(probs[..., 1:80].sum(2), probs[..., 0])
    kc = kind_classes(kinds, probs.reshape(H * W, -1), kconf, 0.4)
    dets = split_instances(frame(depth), kc, PerceptionConfig(mode="learned"))
    assert [(d.kind, d.label, d.pixels) for d in dets] == [("object", "apple", 72)]


def test_touching_objects_of_two_categories_stay_two_instances():
    from mopor_maniskill.perception.detect import kind_classes

    depth = np.full((H, W), 3.0)
    depth[30:36, 10:22] = 2.0  # a mug beside an apple, touching, at one depth
    probs = np.zeros((H * W, N_CLASSES), np.float32)
    probs[:, 0] = 1.0
    mug = class_index("object", "mug")
    area = np.zeros((H, W), bool)
    area[30:36, 10:16] = True
    probs[area.reshape(-1)] = 0.0
    probs[area.reshape(-1), APPLE] = 0.9
    probs[area.reshape(-1), 0] = 0.1
    area2 = np.zeros((H, W), bool)
    area2[30:36, 16:22] = True
    probs[area2.reshape(-1)] = 0.0
    probs[area2.reshape(-1), mug] = 0.9
    probs[area2.reshape(-1), 0] = 0.1
    kinds = (area | area2).astype(int)
    kconf = np.where(area | area2, 0.9, 1.0)
    dets = split_instances(frame(depth), kind_classes(kinds, probs, kconf, 0.4), PerceptionConfig(mode="learned"))
    assert sorted((d.label, d.pixels) for d in dets) == [("apple", 36), ("mug", 36)]


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    torch.manual_seed(0)
    net = SegNet(4)
    net.eval()
    path = tmp_path_factory.mktemp("w") / "segnet.pt"
    save_weights(net, path, {})
    return path


def test_learned_labels_come_from_the_network_not_the_segment_table(weights):
    rng = np.random.default_rng(0)
    depth = rng.uniform(1.0, 3.0, (H, W))
    rgb = rng.integers(0, 255, (H, W, 3)).astype(np.uint8)
    seg = np.zeros((H, W), int)
    seg[20:40, 20:40] = 5
    f = frame(depth, seg, rgb)
    cfg = PerceptionConfig(mode="learned", weights=str(weights), min_pixels=1, min_confidence=0.0)
    right = {5: SimpleNamespace(kind="object", id="cup_0", category="cup", room="k")}
    wrong = {5: SimpleNamespace(kind="receptacle", id="fridge_0", category="fridge", room="k")}
    a, b, c = detect(f, right, cfg), detect(f, wrong, cfg), detect(f, {}, cfg)
    assert a, "the random network labels some pixels"
    key = [(d.kind, d.label, d.pixels) for d in a]
    assert key == [(d.kind, d.label, d.pixels) for d in b] == [(d.kind, d.label, d.pixels) for d in c]
    net_classes = segment(load_segnet(weights), f).classes
    assert {d.label for d in a} <= {CLASS_NAMES[k] for k in np.unique(net_classes)}
    assert all(d.instance_id == "" for d in a)


def test_segment_reads_the_softmax_of_the_network(weights):
    rng = np.random.default_rng(3)
    f = frame(rng.uniform(1.0, 3.0, (H, W)), rgb=rng.integers(0, 255, (H, W, 3)).astype(np.uint8))
    net = load_segnet(weights)
    from mopor_maniskill.perception.segnet import frame_input

    with torch.inference_mode():
        p = torch.softmax(net(frame_input(f.rgb, f.depth_m)), 1)[0].numpy()  # classes x H x W
    seg = segment(net, f)
    assert np.array_equal(seg.classes, p.argmax(0)) and np.allclose(seg.confidence, p.max(0), atol=1e-5)
    assert np.array_equal(seg.logits.argmax(1), p.reshape(N_CLASSES, -1).argmax(0))
    per_kind = np.stack([p[0], p[1:80].sum(0), p[80:].sum(0)])
    assert np.array_equal(seg.kinds, per_kind.argmax(0)) and np.allclose(seg.kind_confidence, per_kind.max(0), atol=1e-5)


def test_kind_class_labels_are_the_kind_classes_of_the_softmax(weights):
    from mopor_maniskill.perception.detect import kind_classes
    from mopor_maniskill.perception.segnet import kind_class_labels

    net = load_segnet(weights)
    rng = np.random.default_rng(5)
    for i in range(2):
        depth = rng.uniform(0.5, 6.0, (H, W))
        depth[: 8 * i] = 0.0  # no return
        f = frame(depth, rgb=rng.integers(0, 255, (H, W, 3)).astype(np.uint8))
        seg = segment(net, f)
        for t in (0.0, 0.4, 0.95):
            assert np.array_equal(kind_class_labels(net, f, t),
                                  kind_classes(seg.kinds, seg.logits, seg.kind_confidence, t)), (i, t)


def test_labels_decided_by_bounds_on_the_kinds_are_those_of_the_full_softmax(monkeypatch):
    """What ``ours`` labels a frame with decides most pixels by bounds on the kinds' summed
    probabilities (the full softmax only where they do not decide): the labels are exactly those
    of the full softmax, at every threshold, for peaked and soft logits and near-ties of kinds."""
    from mopor_maniskill.perception import segnet as sn
    from mopor_maniskill.perception.classes import FIRST_RECEPTACLE
    from mopor_maniskill.perception.detect import kind_classes

    exact_rows = []
    full_softmax = sn._kinds
    monkeypatch.setattr(sn, "_kinds", lambda lg: exact_rows.append(len(lg)) or full_softmax(lg))
    rng = np.random.default_rng(11)
    n = 4000
    logits = rng.normal(0.0, 1.0, (n, N_CLASSES)) * rng.choice([0.3, 3.0, 100.0], (n, 1), p=[0.15, 0.15, 0.7])  # soft to peaked
    tie = rng.random(n) < 0.1  # an object class and a receptacle class within a hair of each other
    logits[tie, 3] = logits[tie].max(1) + 5.0
    logits[tie, FIRST_RECEPTACLE + 2] = logits[tie, 3] - rng.uniform(0, 1e-3, tie.sum())
    logits = torch.as_tensor(logits, dtype=torch.float32)
    _, _, kinds, kconf = full_softmax(logits)
    for t in (0.0, 0.3, 0.4, 0.5, 0.6, 0.95, 1.0):
        exact_rows.clear()
        got = sn.kind_class_labels_of_logits(logits, t)
        want = kind_classes(kinds.numpy(), logits.numpy(), kconf.numpy(), t)
        assert np.array_equal(got, want), t
        if 0.0 < t < 1.0:
            assert 0 < sum(exact_rows) < n / 2, "most rows by the bounds, the near-ties by the softmax"


def test_dataset_balance_makes_a_rare_category_a_crop_centre_as_often_as_a_common_one():
    from mopor_maniskill.perception.segnet_train import Frames, _batch, frames_by_category

    n = 40
    label = np.zeros((n, 64, 64), np.uint8)
    label[:, 5:15, 5:15] = APPLE  # every frame
    mug = class_index("object", "mug")
    label[0, 40:50, 40:50] = mug  # one frame of forty
    frames = Frames(np.zeros((n, 64, 64, 3), np.uint8), np.ones((n, 64, 64), np.float16), label)
    by_cat = frames_by_category(frames)
    assert sorted(by_cat) == [APPLE, mug] and by_cat[mug].tolist() == [0]
    with_objects = np.arange(n)
    rng = np.random.default_rng(0)
    _x, y = _batch(frames, rng, 400, 16, 1.0, with_objects, by_cat)
    share = float(np.mean([(yy == mug).any() for yy in y.numpy()]))
    _x, y = _batch(frames, np.random.default_rng(0), 400, 16, 1.0, with_objects)
    per_frame = float(np.mean([(yy == mug).any() for yy in y.numpy()]))
    assert share > 0.35 and per_frame < 0.1


def test_support_balance_makes_objects_on_a_rare_support_crop_centres_as_often_as_on_a_common_one():
    from mopor_maniskill.perception.segnet_train import (
        Frames,
        _batch,
        frames_by_category,
        objects_by_support,
    )

    n = 40
    label = np.zeros((n, 64, 64), np.uint8)
    counter, sofa = class_index("receptacle", "counter"), class_index("receptacle", "sofa")
    label[:, 15:30, 0:30] = counter
    label[:, 10:15, 10:15] = APPLE  # an apple on the counter in every frame
    label[0, 45:64, 34:64] = sofa
    label[0, 40:45, 45:50] = APPLE  # one frame of forty: an apple on the sofa
    frames = Frames(np.zeros((n, 64, 64, 3), np.uint8), np.ones((n, 64, 64), np.float16), label)
    by_support = objects_by_support(frames)
    assert sorted(by_support) == [counter, sofa] and by_support[sofa][:, :2].tolist() == [[0, APPLE]]
    assert len(by_support[counter]) == n
    with_objects = np.arange(n)

    def on_sofa(by_support):
        _x, y = _batch(frames, np.random.default_rng(0), 400, 16, 1.0, with_objects, frames_by_category(frames),
                       by_support)
        return float(np.mean([(yy == sofa).any() and (yy == APPLE).any() for yy in y.numpy()]))

    assert on_sofa(by_support) > 0.15 and on_sofa(None) < 0.05


def test_class_weights_favour_rare_classes():
    label = np.zeros(10000, np.uint8)
    label[:10] = APPLE
    label[10:2000] = class_index("receptacle", "fridge")
    w = class_weights(label, max_weight=1e9)
    assert w[APPLE] > w[class_index("receptacle", "fridge")] > w[0]


def det(label: str, center, kind: str = "object", n: int = 30, half: float = 0.03) -> Detection:
    rng = np.random.default_rng(abs(hash((label, tuple(center)))) % 2**32)
    pts = np.asarray(center) + rng.uniform(-half, half, (n, 3))
    return Detection(kind, "", label, "", n, points=pts, viewpoint=(0.0, 0.0, 1.0))


def test_memory_associates_views_by_label_and_place():
    mem = LearnedMemory(PerceptionConfig(mode="learned"))
    mem.add([det("apple", (1, 0, 0.5)), det("apple", (1.5, 0, 0.5))])  # two apples in one frame
    mem.add([det("apple", (1.01, 0, 0.5)), det("apple", (1.49, 0, 0.5))])  # seen again
    objs = mem.objects()
    assert [o.label for o in objs] == ["apple", "apple"]
    assert sorted(o.n_views for o in objs) == [2, 2]
    mem.add([det("mug", (3, 0, 0.5))])
    assert len(mem.objects()) == 3


def test_grounding_merges_tracks_of_one_object_and_votes_their_label():
    def grounder(kind, box: Box3D):
        return ("apple_7", "") if abs(box.center[0] - 1.0) < 0.2 else None

    mem = LearnedMemory(PerceptionConfig(mode="learned"), grounder=grounder)
    mem.add([det("apple", (1, 0, 0.5))])
    mem.add([det("apple", (1, 0, 0.5))])
    mem.add([det("orange", (1.02, 0, 0.5))])  # one view labelled wrongly: its own track
    mem.add([det("apple", (5, 0, 0.5))])  # nothing there: a false detection
    objs = mem.objects()
    assert [(o.object_id, o.label, o.n_views) for o in objs] == [("apple_7", "apple", 3)]
    assert mem.ungrounded["object"] == 1
    assert mem.seen("object") == {"apple_7"}
    mem.forget("object", "apple_7")
    assert mem.objects() == ()


def test_an_object_is_grounded_where_it_was_seen_not_where_it_is_when_read():
    # an object in an open drawer: seen at x = 0.6; the drawer closes and carries it to x = 0.3
    where = {"headphones_0": 0.6}

    def grounder(kind, box: Box3D):
        return ("headphones_0", "") if abs(box.center[0] - where["headphones_0"]) < 0.1 else None

    mem = LearnedMemory(PerceptionConfig(mode="learned"), grounder=grounder)
    mem.add([det("headphones", (0.6, 0, 0.2)), det("mug", (2.0, 0, 0.5))])  # the mug: nothing there
    where["headphones_0"] = 0.3
    objs = mem.objects()
    assert [(o.object_id, o.label) for o in objs] == [("headphones_0", "headphones")]
    assert abs(objs[0].box.center[0] - 0.6) < 0.02  # the box is what was seen
    assert mem.ungrounded["object"] == 1 and len(mem.rough_boxes()) == 1
    mem.add([det("headphones", (0.3, 0, 0.2))])  # seen again in its new place: the same object
    assert [o.object_id for o in mem.objects()] == ["headphones_0"]
    mem.forget("object", "headphones_0")
    assert mem.objects() == ()


def test_an_object_box_is_its_largest_track_not_the_fringes_that_touch_it():
    # a bottle on a shelf: its own track (many points, its label) and a fringe the network bled
    # onto the panel behind it (few points, another label), which touches it and so grounds to it
    mem = LearnedMemory(PerceptionConfig(mode="learned"), grounder=lambda kind, box: ("shampoo_0", ""))
    for _ in range(3):
        mem.add([det("shampoo", (1.0, 0.0, 1.0), n=200), det("strawberry_box", (1.0, 0.15, 1.0), n=20, half=0.08)])
    mem.add([det("strawberry_box", (1.0, 0.15, 1.0), n=20, half=0.08)])
    (obj,) = mem.objects()
    assert obj.label == "shampoo" and obj.n_views == 7  # by points, not by views (3 against 4)
    assert abs(obj.box.center[1]) < 0.01 and obj.box.size[1] < 0.07


def test_receptacle_views_from_two_sides_fuse():
    mem = LearnedMemory(PerceptionConfig(mode="learned"))
    mem.add([det("fridge", (2.0, 0, 0.8), "receptacle", 200, 0.3)])
    mem.add([det("fridge", (2.5, 0, 0.8), "receptacle", 200, 0.3)])
    recs = mem.receptacles()
    assert len(recs) == 1 and recs[0].category == "fridge"


def test_shipped_weights_load_and_fit_the_budget():
    from mopor_maniskill.perception.segnet import SHIPPED_WEIGHTS

    assert SHIPPED_WEIGHTS.is_file() and SHIPPED_WEIGHTS.stat().st_size <= 20 * 2**20
    net = load_segnet()
    assert net.n_classes == N_CLASSES
    f = frame(np.full((H, W), 2.0))
    assert segment(net, f).classes.shape == (H, W)


def test_a_track_that_changes_its_majority_label_is_found_by_the_new_one():
    mem = LearnedMemory(PerceptionConfig(mode="learned"))
    for label in ("apple", "orange", "orange"):  # one object, labelled apple once, orange twice
        mem.add([det(label, (1, 0, 0.5))])
    mem.add([det("orange", (1.01, 0, 0.5))])  # joins it: its majority label is now orange
    objs = mem.objects()
    assert [(o.label, o.n_views) for o in objs] == [("apple", 1), ("orange", 3)]


def test_a_grounded_group_box_follows_new_points():
    mem = LearnedMemory(PerceptionConfig(mode="learned"), grounder=lambda kind, box: ("apple_7", ""))
    mem.add([det("apple", (1, 0, 0.5))])
    mem.add([det("orange", (1, 0, 0.5))])  # two tracks, one object
    first = mem.objects()[0].box
    assert mem.objects()[0].box == first  # read again: the same box
    mem.add([det("apple", (1.04, 0, 0.5), n=40)])  # more of it, further along x
    assert mem.objects()[0].box.center[0] > first.center[0] + 0.005


def _grounding_env(objects, receptacles):
    """A stand-in env: ``objects`` {id: (position, size, yaw)}, ``receptacles`` (id, room, x, y, yaw, sx, sy)."""
    from mopor_maniskill.core.episode import Pose2D

    def quat(yaw):  # wxyz of a rotation about z
        return SimpleNamespace(q=np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]))

    spec = SimpleNamespace(
        object=lambda oid: SimpleNamespace(size=objects[oid][1]),
        receptacles=[SimpleNamespace(id=r[0], room=r[1], pose=Pose2D(r[2], r[3], r[4]), size=(r[5], r[6], 0.8))
                     for r in receptacles])
    u = SimpleNamespace(episode_spec=spec, object_positions=lambda: {k: np.asarray(v[0], float) for k, v in objects.items()},
                        scene_builder=SimpleNamespace(objects={k: SimpleNamespace(_objs=[SimpleNamespace(pose=quat(v[2]))])
                                                               for k, v in objects.items()}))
    return SimpleNamespace(unwrapped=u)


def test_position_grounder_grounds_many_boxes_as_one_by_one():
    from mopor_maniskill.skills.grounding import PositionGrounder

    env = _grounding_env({"mug_0": ((1.0, 0.0, 0.8), (0.1, 0.1, 0.12), 0.0),
                          "pen_0": ((1.12, 0.0, 0.8), (0.3, 0.02, 0.02), np.pi / 2),  # long along y
                          "box_0": ((3.0, 2.0, 0.4), (0.2, 0.2, 0.2), 0.3)},
                         [("table_0", "kitchen", 1.0, 0.0, 0.0, 1.2, 0.6), ("sofa_0", "living", 3.0, 2.0, np.pi / 2, 2.0, 0.8)])
    g = PositionGrounder(env)
    boxes = [Box3D((1.0, 0.0, 0.8), (0.08, 0.08, 0.1), 0.0),  # on the mug
             Box3D((1.12, 0.13, 0.8), (0.02, 0.02, 0.02), 0.0),  # the pen's end: along y, 13 cm from its centre
             Box3D((1.3, 0.0, 0.8), (0.02, 0.02, 0.02), 0.0),  # nothing within 5 cm
             Box3D((3.0, 2.0, 0.45), (0.1, 0.1, 0.1), 0.0)]
    assert g.ground_all("object", boxes) == [("mug_0", ""), ("pen_0", ""), None, ("box_0", "")]
    assert [g("object", b) for b in boxes] == g.ground_all("object", boxes)
    recs = [Box3D((1.5, 0.2, 0.4), (0.2, 0.2, 0.2), 0.0),  # in the table's footprint grown by 20 cm
            Box3D((3.3, 3.0, 0.4), (0.2, 0.2, 0.2), 0.0),  # the sofa runs along y
            Box3D((1.0, 0.6, 0.4), (0.2, 0.2, 0.2), 0.0)]  # 30 cm beside the table: 10 cm past the margin
    assert g.ground_all("receptacle", recs) == [("table_0", "kitchen"), ("sofa_0", "living"), None]
    assert g.ground_all("wall", recs) == [None] * 3 and g.ground_all("object", []) == []


def _frames_folder(folder, seed: int, n: int = 3):
    rng = np.random.default_rng(seed)
    folder.mkdir()
    label = np.zeros((n, 64, 64), np.uint8)
    label[:, 20:30, 20:30] = APPLE
    np.savez_compressed(folder / "a.npz", rgb=rng.integers(0, 255, (n, 64, 64, 3)).astype(np.uint8),
                        depth=rng.uniform(0.5, 3.0, (n, 64, 64)).astype(np.float16), label=label,
                        instance=(label > 0).astype(np.uint16))
    return folder


def test_training_pools_folders_and_warm_starts(tmp_path, weights):
    from mopor_maniskill.perception.segnet import read_segnet
    from mopor_maniskill.perception.segnet_train import TrainConfig, load_frames, train

    a, b = _frames_folder(tmp_path / "primitive", 1), _frames_folder(tmp_path / "real", 2, n=2)
    assert len(load_frames([a, b])) == 5 and len(load_frames(a)) == 3
    out = tmp_path / "w.pt"
    cfg = TrainConfig(minutes=0.01, batch=1, crop=32, width=12, init=str(weights))  # the start's width (4) wins
    train([a, b], out, cfg, log=lambda m: None)
    ckpt = torch.load(out, weights_only=True)
    assert ckpt["meta"]["data"] == [str(a), str(b)] and ckpt["meta"]["frames"] == 5
    assert ckpt["meta"]["iterations"] >= 1
    assert read_segnet(out).width == 4
    start, trained = read_segnet(weights).state_dict(), read_segnet(out).state_dict()
    assert any(not torch.equal(start[k], trained[k]) for k in start)  # it trained from the start weights
    with pytest.raises(FileNotFoundError):
        load_frames([a, tmp_path / "missing"])


def test_rough_boxes_leave_out_false_detections():
    mem = LearnedMemory(PerceptionConfig(mode="learned"),
                        grounder=lambda kind, box: ("apple_7", "") if abs(box.center[0] - 1.0) < 0.2 else None)
    mem.add([det("apple", (1, 0, 0.5)), det("mug", (4, 0, 0.5))])  # the mug: nothing there
    rough = mem.rough_boxes()
    assert len(rough) == 1 and abs(rough[0].center[0] - 1.0) < 0.02 and max(rough[0].size) < 0.07
    assert len(LearnedMemory(PerceptionConfig(mode="learned")).rough_boxes()) == 0


def test_evaluation_scores_each_confidence_threshold_from_one_pass(tmp_path, weights):
    from mopor_maniskill.perception.segnet_eval import evaluate_folders

    folder = _frames_folder(tmp_path / "heldout", 3)
    rows = evaluate_folders([folder], weights, tmp_path / "e.csv", (4,), 0.5, min_confidence=(0.0, 0.99),
                            log=lambda m: None)
    pooled = {r["min_confidence"]: r for r in rows if r["category"] == "ALL objects"}
    assert set(pooled) == {0.0, 0.99} and pooled[0.0]["instances"] == pooled[0.99]["instances"] == 3
    assert pooled[0.99]["predicted"] <= pooled[0.0]["predicted"]  # a stricter threshold predicts less
    assert (tmp_path / "e.csv").read_text().count("ALL objects") == 2


def test_kind_loss_prices_an_object_read_as_the_receptacle_under_it_above_one_read_as_another_object():
    from mopor_maniskill.perception.classes import N_CLASSES
    from mopor_maniskill.perception.segnet_train import kind_weights, segmentation_loss

    y = torch.full((1, 1, 1), APPLE, dtype=torch.int64)
    as_mug, as_table = torch.zeros(1, N_CLASSES, 1, 1), torch.zeros(1, N_CLASSES, 1, 1)
    as_mug[0, class_index("object", "mug")] = 8.0
    as_table[0, class_index("receptacle", "dining_table")] = 8.0
    w = torch.ones(N_CLASSES)
    kw = torch.ones(3)
    # the class term alone: the same price for both mistakes
    assert torch.isclose(segmentation_loss(as_mug, y, w), segmentation_loss(as_table, y, w))
    assert segmentation_loss(as_table, y, w, kw, 1.0) > segmentation_loss(as_mug, y, w, kw, 1.0) + 3.0
    label = np.zeros((100,), np.uint8)
    label[:2] = APPLE
    label[2:30] = class_index("receptacle", "dining_table")
    kwt = kind_weights(label)
    assert kwt[1] > kwt[2] > kwt[0] and np.isclose((kwt * np.array([0.7, 0.02, 0.28])).sum(), 1.0)
    with pytest.raises(ValueError, match="kind_loss"):
        from mopor_maniskill.perception.segnet_train import TrainConfig
        TrainConfig(kind_loss=-1.0)
