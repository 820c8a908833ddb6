"""Benchmark generator: every claimed property holds, episodes are reproducible, bad requests fail early."""

import json

import pytest

from mopor_maniskill.benchmark.generator import GenerationError, generate_episode
from mopor_maniskill.benchmark.splits import SPLITS, SplitConfig, get_split
from mopor_maniskill.benchmark.validate import check_episode
from mopor_maniskill.commands import generate as generate_cmd
from mopor_maniskill.commands import validate as validate_cmd
from mopor_maniskill.core.episode import EpisodeSpec


def _assert_matches_split(spec, split):
    t = spec.tags
    assert (t.n_objects, t.n_visible, t.n_po, t.n_fo, t.n_swap_pairs, t.n_blocked) == (
        split.n_objects, split.n_visible, split.n_po, split.n_fo, split.n_swap_pairs, split.n_blocked)
    assert all(o.misplaced for o in spec.objects)
    assert len(spec.layout.rooms) == split.n_rooms


@pytest.mark.parametrize("split", ["multi-10-po", "multi-10-fo", "single-room-5", "single-room-10"])
@pytest.mark.parametrize("index", range(3))
def test_small_splits_hold_every_claim(split, index):
    spec = generate_episode(split, 11, index)
    _assert_matches_split(spec, get_split(split))
    assert check_episode(spec, spec.episode_id) == []


@pytest.mark.slow
def test_an_episode_deep_in_the_attempt_tail_is_generated():
    # seed 23 multi-20-po episode 15 takes 82 attempts; with 60 it was a GenerationError, a
    # failure for every method in the table
    spec = generate_episode("multi-20-po", 23, 15)
    assert int(spec.generator["attempt"]) >= 60
    _assert_matches_split(spec, get_split("multi-20-po"))


@pytest.mark.slow
@pytest.mark.parametrize("split", [s for s in SPLITS if not s.startswith(("multi-10", "single-room"))])
def test_every_other_split_holds_every_claim(split):
    spec = generate_episode(split, 11, 0)
    _assert_matches_split(spec, get_split(split))
    assert check_episode(spec, spec.episode_id) == []


def test_deterministic_and_round_trips():
    a = generate_episode("multi-10-po", 3, 1)
    b = generate_episode("multi-10-po", 3, 1)
    assert a.to_json() == b.to_json()
    assert EpisodeSpec.from_json(a.to_json()) == a
    assert generate_episode("multi-10-po", 3, 2).to_json() != a.to_json()


def test_unknown_split_lists_the_known_ones():
    with pytest.raises(KeyError, match="multi-10-po.*large-100"):
        get_split("multi-11-po")


def test_impossible_counts_are_refused():
    with pytest.raises(ValueError, match="swap pairs"):
        SplitConfig("x", 10, 6, 4, 0, 6, 0, 4)
    with pytest.raises(ValueError, match="must equal"):
        SplitConfig("x", 10, 6, 3, 0, 2, 1, 4)
    too_many_fo = SplitConfig("x", 1000, 0, 0, 1000, 0, 0, 4)
    with pytest.raises(GenerationError, match="F.O. objects exceed"):
        generate_episode(too_many_fo, 0, 0)


def test_generate_command_is_byte_identical_and_writes_nothing_on_failure(tmp_path, capsys):
    out1, out2 = tmp_path / "a", tmp_path / "b"
    for out in (out1, out2):
        assert generate_cmd.main(["--split", "multi-10-fo", "--count", "2", "--seed", "5", "--out", str(out)]) == 0
    files = sorted(p.name for p in out1.iterdir())
    assert files == sorted(p.name for p in out2.iterdir()) and "index.json" in files and len(files) == 3
    for name in files:
        assert (out1 / name).read_bytes() == (out2 / name).read_bytes()
    index = json.loads((out1 / "index.json").read_text())
    assert [e["tags"]["n_fo"] for e in index["episodes"]] == [4, 4]
    bad = tmp_path / "bad"
    assert generate_cmd.main(["--split", "multi-10-po", "--count", "1", "--out", str(bad), "--objects", "1000",
                              "--visible", "0", "--po", "0", "--fo", "1000", "--swap-pairs", "0", "--blocked", "0"]) == 1
    assert not bad.exists()
    assert "nothing written" in capsys.readouterr().err
    assert generate_cmd.main(["--split", "multi-9-po", "--out", str(bad)]) == 2


def test_validate_command_flags_a_false_tag(tmp_path, capsys):
    spec = generate_episode("multi-10-po", 2, 0)
    good = tmp_path / "good.json"
    good.write_text(spec.to_json())
    assert validate_cmd.main([str(good), "--no-physics"]) == 0
    d = json.loads(spec.to_json())
    d["tags"]["n_swap_pairs"] = 3
    vis = next(o for o in d["objects"] if o["observability"] == "visible")
    vis["observability"] = "po"
    d["tags"]["n_visible"] -= 1
    d["tags"]["n_po"] += 1
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(d))
    capsys.readouterr()
    assert validate_cmd.main([str(bad), "--no-physics"]) == 1
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln]
    assert any("n_swap_pairs=3" in ln for ln in lines)
    assert any(vis["id"] in ln and "first view test says visible" in ln for ln in lines)
    assert all(ln.startswith(str(bad)) for ln in lines)


def test_unseen_objects_sit_where_commonsense_puts_them():
    """Hidden objects sit at one of their catalog places (misplaced ones, or tidy ones of their
    kind when a swap partner kept alike left them there), so a commonsense searcher can beat
    random search. (Generator v2 managed 5 of these 24; v3 gives 18.)"""
    from mopor_maniskill.core.object_catalog import OBJECT_CATEGORIES

    plausible = total = 0
    for index in range(6):
        spec = generate_episode("multi-10-fo", 3, index)
        room_type = {r.id: r.type for r in spec.layout.rooms}
        for o in spec.objects:
            if o.observability == "visible":
                continue
            cat = OBJECT_CATEGORIES[o.category]
            rec = spec.receptacle(o.current.receptacle_id)
            key = f"{room_type[rec.room]}|{rec.category}"
            total += 1
            plausible += key in dict(cat.misplaced) or key in dict(cat.tidy)
    assert total == 24
    assert plausible / total >= 0.6, f"only {plausible}/{total} unseen objects in plausible places"


def test_a_place_behind_doors_hidden_by_other_objects_is_refused():
    # seed 3434 multi-40-fo episodes 0 and 3 (before the rule): a cup and a screwdriver at the
    # back of kitchen cabinets' bottom shelves, behind objects placed after them; no look into
    # the opened cabinet showed them, so no exploring agent could complete the episode
    import dataclasses
    import math

    from mopor_maniskill.benchmark.generator import GeneratorConfig, _Attempt, episode_seed
    from mopor_maniskill.core.episode import Placement

    spec = generate_episode("multi-10-fo", 11, 0)
    cfg = GeneratorConfig()
    attempt = int(spec.generator["attempt"])
    layout_seed = episode_seed("multi-10-fo|layout", 11, 0, attempt // cfg.attempts_per_layout)
    att = _Attempt(get_split("multi-10-fo"), spec.seed, cfg, layout_seed=layout_seed)
    inside = [o for o in spec.objects
              if spec.receptacle(o.current.receptacle_id).surface(o.current.surface_id).enclosed
              and spec.receptacle(o.current.receptacle_id).surface(o.current.surface_id).link == "body"]
    assert inside, "the fixture episode has an object behind doors"
    target = inside[0]
    assert all(att._findable_among(spec, o, ph) for o in spec.objects for ph in ("goal", "current"))

    rec = spec.receptacle(target.current.receptacle_id)
    yaw = rec.pose.yaw
    x, y, z = target.current.position
    front = (x + 0.12 * math.sin(yaw), y - 0.12 * math.cos(yaw), z)  # toward the doors (local -y)
    wall = max(target.size) * 3
    other = next(o for o in spec.objects if o.id != target.id)
    blocker = dataclasses.replace(other, size=(wall, 0.04, wall),
                                  current=Placement(rec.id, target.current.surface_id, front, yaw))
    hidden = dataclasses.replace(spec, objects=tuple(blocker if o.id == other.id else o for o in spec.objects))
    assert not att._findable_among(hidden, target, "current")
    assert att._findable_among(hidden, target, "goal")


def test_swap_partners_are_of_two_categories():
    # before mopor-gen/6 one swap pair in seven was two objects of one category (two board games
    # trading places on a TV stand): swapped they look tidy, and no agent that perceives
    # categories can tell; every learned-perception method gave up on seed 6565 multi-10-po #15
    for split in ("multi-10-po", "multi-10-fo"):
        sp = get_split(split)
        for index in range(6):
            spec = generate_episode(split, 6565, index)
            for k in range(sp.n_swap_pairs):
                a, b = spec.objects[2 * k], spec.objects[2 * k + 1]
                assert a.current.receptacle_id == b.goal.receptacle_id  # the pair is a swap
                assert a.category != b.category, (split, index, a.id, b.id)
