"""Algorithm 1 end to end in the simulator, and `mopor eval`'s files, on a small split.

One single-room-5 episode (5 objects at quarter-turn headings, a swap pair, 2 partially observable): ``ours`` stepped
decision by decision, then a two-method ``run_eval`` whose CSV and summaries are read back.
"""

from __future__ import annotations

import csv
import json
import math

import pytest

from mopor_maniskill.benchmark.generator import generate_episode
from mopor_maniskill.core.planning import PickPlace, Search
from mopor_maniskill.eval.driver import EvalRun, EvalRunError, run_eval
from mopor_maniskill.eval.episode_task import make_env
from mopor_maniskill.eval.rows import COLUMNS
from mopor_maniskill.eval.runner import EpisodeRunner
from mopor_maniskill.eval.task import EvalConfig
from mopor_maniskill.skills.scene import object_yaw

pytestmark = [pytest.mark.sim, pytest.mark.slow]

SPLIT, SEED, INDEX = "single-room-5", 11, 2
CONFIG = EvalConfig()  # 128 px: at 96 px a 6 cm cube on a far shelf is under the pixel threshold


@pytest.fixture(scope="module")
def stepped():
    """``ours`` run one decision at a time; yields (runner, [(decision, step record), ...])."""
    spec = generate_episode(SPLIT, SEED, INDEX)
    env = make_env(spec, CONFIG)
    env.reset()
    runner = EpisodeRunner(env, "ours", CONFIG, seed=1)
    runner.explore_goal()
    runner.observe_current()
    trace = []
    runner.placed_yaws = []  # per step: (the world model's heading of the moved object, the simulator's)
    while not runner.finished:
        d = runner.decide()
        trace.append((d, runner.execute(d)))
        oid = d.action.object_id
        o = runner.wm.object(oid)
        runner.placed_yaws.append(None if o.current is None else (o.current.box.yaw, object_yaw(env, oid)))
    yield runner, spec, trace
    env.close()


def test_every_goal_object_is_found_in_the_goal_state(stepped):
    runner, spec, _ = stepped
    assert {o.object_id for o in runner.goal_objects} == {o.id for o in spec.objects}


def test_planner_choices_are_valid_for_the_state_it_saw(stepped):
    _, _, trace = stepped
    for d, _ in trace:
        a = d.action
        o = d.state.object(a.object_id)
        if isinstance(a, Search):
            assert o.unseen and a.receptacle_id in o.candidate_receptacles
        else:
            assert isinstance(a, PickPlace) and o.actionable and not o.unseen
            assert a.target in ("goal", "buffer")


def test_unseen_objects_are_discovered_and_the_episode_succeeds(stepped):
    runner, spec, trace = stepped
    n_unseen = runner.outcome.n_unseen_start
    assert n_unseen >= 1  # the split has partially observable objects
    found = {f for _, s in trace for f in s.found}
    assert found == runner.outcome.unseen_start
    assert runner.u.evaluate()["success"].item()
    assert not runner.abandoned
    # every object was put at its goal by a pick-place step (buffers are detours, not ends)
    placed = {s.object_id for _, s in trace if s.kind == "pick-place" and s.success}
    assert placed == {o.id for o in spec.objects}


def test_swap_goes_through_a_buffer(stepped):
    _, spec, trace = stepped
    assert spec.tags.n_swap_pairs >= 1
    assert any(s.kind == "buffer" and s.success for _, s in trace)


def test_a_placed_object_is_remembered_at_the_heading_it_was_put_down_with(stepped):
    # recorded at heading 0 instead, a buffered elongated object can seem to overlap the swap
    # partner's goal, and the next resolution buffers the partner too (an extra step)
    runner, _, trace = stepped
    checked = 0
    for (_, s), yaws in zip(trace, runner.placed_yaws):
        if s.kind in ("buffer", "pick-place") and s.success and yaws is not None:
            diff = (yaws[0] - yaws[1] + math.pi / 2) % math.pi - math.pi / 2  # a box is symmetric under pi
            assert abs(diff) < 0.05, f"step {s.index} {s.object_id}: remembered yaw {yaws[0]:.2f}, true {yaws[1]:.2f}"
            checked += 1
    assert checked >= 1


def test_traversal_is_the_sum_of_the_steps(stepped):
    runner, _, trace = stepped
    assert runner.outcome.traversal_m == pytest.approx(sum(s.traversal_m for _, s in trace))
    assert all(s.traversal_m >= 0 for _, s in trace)


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "run"
    run = EvalRun(("oracle", "ours-gt"), (SPLIT,), 1, SEED, out, CONFIG, workers=1, progress=False)
    return run, run_eval(run)


def test_run_eval_writes_rows_summaries_and_refuses_to_overwrite(local_run):
    run, rows = local_run
    out = run.out
    assert len(rows) == 2
    with open(out / "episodes.csv") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == tuple(COLUMNS)
        got = {r["method"]: r for r in reader}
    assert set(got) == {"oracle", "ours-gt"}
    for r in got.values():
        assert r["episode_id"] == f"{SPLIT}-s{SEED}-0000"  # one episode per split: index 0
        assert r["error"] == "" and r["success"] in ("True", "true", "1")
        # the oracle TTL column is the oracle row's TTL on the same episode
        assert float(r["oracle_ttl_m"]) == pytest.approx(float(got["oracle"]["ttl_m"]))
    assert not math.isnan(float(got["ours-gt"]["srn"]))
    md = (out / "summary.md").read_text()
    assert "SRN" in md and "EOD" in md and "TTL" in md and "Ours-GT" in md
    assert (out / "ttl_vs_objects.png").stat().st_size > 1000
    meta = json.loads((out / "run.json").read_text())
    assert meta["config"]["methods"] == ["oracle", "ours-gt"] and meta["git_sha"] == rows[0].git_sha
    with pytest.raises(EvalRunError, match="resume"):
        run_eval(run)
    # resume with nothing left to do keeps the rows
    again = run_eval(EvalRun(run.methods, run.splits, 1, SEED, out, CONFIG, workers=1, resume=True,
                             progress=False))
    assert len(again) == 2


TIMINGS = ("perception_s", "planning_s", "skills_s", "wall_s")


@pytest.mark.ray
def test_ray_backend_gives_the_same_rows_as_local(local_run, tmp_path):
    """A real episode on a real local Ray runtime: the same row as the local backend, timings aside."""
    ray = pytest.importorskip("ray")
    _, rows = local_run
    want = next(r for r in rows if r.method == "oracle").to_dict()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        got_rows = run_eval(EvalRun(("oracle",), (SPLIT,), 1, SEED, tmp_path / "ray", CONFIG,
                                    workers=1, backend="ray", progress=False))
    finally:
        ray.shutdown()
    got = got_rows[0].to_dict()
    for k in want:
        if k in TIMINGS:
            continue
        a, b = want[k], got[k]
        assert a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)), k
