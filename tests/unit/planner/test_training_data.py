"""What the planner is trained on: bounded features inside the recorded training range, MDPs of
generated benchmark episodes, and ε-greedy Q rollouts beside the expert data."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from mopor_maniskill.policies.planner.baselines import NearestPlanner
from mopor_maniskill.policies.planner.checkpoint import (
    DEFAULT_CHECKPOINT,
    load_checkpoint,
    save_checkpoint,
)
from mopor_maniskill.policies.planner.data import (
    collect_chunk,
    collect_q_rollouts,
    feature_range,
    merge_transitions,
)
from mopor_maniskill.policies.planner.dsg import (
    NODE_FEATURES,
    NODE_FEATURES_V1,
    build_dsg,
    candidates_feature,
)
from mopor_maniskill.policies.planner.episode_pool import (
    MIN_TRAIN_EPISODE_SEED,
    load_pool_episode,
    pool_mdp,
    uodm_candidates,
)
from mopor_maniskill.policies.planner.generator import PARTIAL, TRAIN, random_mdp
from mopor_maniskill.policies.planner.gnn import DSGQNet, QNetConfig
from mopor_maniskill.policies.planner.mdp import run_episode
from mopor_maniskill.policies.planner.policy import DSGCQLPlanner
from mopor_maniskill.policies.planner.train_args import TrainArgs

ARGS = TrainArgs(seed=5, episodes=4, min_objects=6, max_objects=12, pool_frac=0.0, q_epsilon=(0.0, 0.0))


class ByNameRanker:
    """A stand-in for UODM: scores receptacles by their id (deterministic, no encoder)."""

    def rank_receptacles_batch(self, labels, cands):
        ranked = sorted(((c.id, float(len(c.id))) for c in cands), key=lambda t: (-t[1], t[0]))
        return [ranked for _ in labels]


@pytest.fixture(scope="module")
def pool_episode(tmp_path_factory):
    return load_pool_episode("multi-10-po", MIN_TRAIN_EPISODE_SEED, 0,
                             tmp_path_factory.mktemp("pool"), model=ByNameRanker())


# ---- feature normalisation --------------------------------------------------------------------
def test_candidate_feature_is_bounded_and_monotone():
    n = np.arange(0, 500)
    f = candidates_feature(n)
    assert f[0] == 0.0 and np.all(f >= 0) and np.all(f <= 1.0) and np.all(np.diff(f) >= 0)
    assert f[20] < 1.0 and f[3] < f[20]  # 3 and 20 candidates are told apart
    assert np.allclose(candidates_feature(n, NODE_FEATURES_V1), n / 3.0)  # the old layout, for old weights


def _run_time_graph(pool_episode, node_features=NODE_FEATURES):
    state = pool_mdp(pool_episode).reset()
    assert max(len(o.candidate_receptacles) for o in state.objects) >= 15  # a full, run-time-sized list
    return build_dsg(state, node_features=node_features)


def test_run_time_state_is_normalised_to_a_bounded_range(pool_episode):
    """A state of a generated benchmark episode (every receptacle a candidate, as at run time):
    every node feature but the positions and distances lies in [0, 1] in this code's layout."""
    g = _run_time_graph(pool_episode)
    for k, name in enumerate(NODE_FEATURES):
        if name not in ("rel_x", "rel_y", "agent_to_source", "carry"):
            assert 0.0 <= g.x[:, k].min() and g.x[:, k].max() <= 1.0, name
    assert 0.0 < g.x[:, NODE_FEATURES.index("candidates_log")].max() < 1.0


def test_run_time_state_lies_inside_a_recorded_training_range(pool_episode, tmp_path):
    """The training range a checkpoint records over this code's random training instances
    (no benchmark episode among them) holds a generated episode's run-time state."""
    args = TrainArgs(**{**ARGS.__dict__, "min_objects": 30, "max_objects": 40, "expert_window": 4})
    data = collect_chunk(args, range(2))
    net = DSGQNet(QNetConfig(hidden=8, layers=1, heads=1))
    _, meta = load_checkpoint(save_checkpoint(net, tmp_path / "q.pt", {"feature_range": feature_range(data.states)}))
    _assert_inside(_run_time_graph(pool_episode), meta["feature_range"])


def _assert_inside(g, fr) -> None:
    for k, name in enumerate(NODE_FEATURES):
        lo, hi = fr["node"][name]
        assert lo - 1e-6 <= g.x[:, k].min() and g.x[:, k].max() <= hi + 1e-6, (name, g.x[:, k].min(), g.x[:, k].max(), lo, hi)
    d = np.concatenate([g.d_agent, g.carry, g.d_goal_src.ravel()])
    lo, hi = fr["edge_distance"]
    assert lo - 1e-6 <= d.min() and d.max() <= hi + 1e-6


@pytest.mark.xfail(strict=True, reason="the shipped weights were trained on 3-item candidate lists (issue 27, part 4)")
def test_shipped_weights_see_run_time_candidate_counts_they_were_trained_on(pool_episode):
    """The shipped checkpoint: its node layout's features of a run-time state inside what it
    was trained on. The shipped weights predate this (3-item lists, count / 3 <= 1 in training,
    ~7 at run time), hence the strict xfail: retrained weights that record their range and hold
    the state make it pass, and the marker must go."""
    net, meta = load_checkpoint(DEFAULT_CHECKPOINT)
    g = _run_time_graph(pool_episode, net.node_features)
    if "feature_range" in meta:
        _assert_inside(g, meta["feature_range"])
    else:  # the first shipped weights: 3-item candidate lists, so the count feature never exceeded 1
        assert g.x[:, len(NODE_FEATURES) - 1].max() <= 1.0, "run-time candidate count outside the training range"


def test_feature_range_covers_the_data():
    data = collect_chunk(ARGS, range(2))
    fr = feature_range(data.states)
    assert set(fr["node"]) == set(NODE_FEATURES)
    x = np.concatenate([g.x for g in data.states])
    for k, name in enumerate(NODE_FEATURES):
        assert fr["node"][name] == [pytest.approx(float(x[:, k].min())), pytest.approx(float(x[:, k].max()))]


def test_training_candidates_are_run_time_sized():
    """TRAIN and PARTIAL list every receptacle (goal receptacle last), the true one ranked ~5th
    on average, as the shipped UODM ranks benchmark objects; not 3 items with the true one first."""
    sizes, ranks = [], []
    for e in range(40):
        mdp = random_mdp(TRAIN, np.random.default_rng([11, e]), 20)
        for i, c in mdp.start_candidates.items():
            sizes.append(len(c) / len(mdp.receptacle_ids))
            ranks.append(c.index(int(mdp.start_receptacle[i])))
    assert min(sizes) == 1.0 and 3.0 < np.mean(ranks) < 7.0
    mdp = random_mdp(PARTIAL, np.random.default_rng(0), 20)
    assert all(len(c) == len(mdp.receptacle_ids) for c in mdp.start_candidates.values())


# ---- MDPs of generated benchmark episodes -----------------------------------------------------
def test_pool_episode_gives_a_valid_plan(pool_episode):
    mdp = pool_mdp(pool_episode)
    spec_unseen = [i for i, ob in enumerate(mdp.observability) if ob != "visible"]
    assert spec_unseen and set(mdp.start_candidates) == set(spec_unseen)
    for c in mdp.start_candidates.values():
        assert sorted(c) == list(range(len(mdp.receptacle_ids)))  # every receptacle once
    r = run_episode(mdp, DSGCQLPlanner())
    assert r["success"] and r["n_invalid"] == 0 and r["ttl_m"] > 0


def test_uodm_candidates_put_the_goal_receptacle_last(pool_episode):
    from mopor_maniskill.core.episode import EpisodeSpec

    spec = EpisodeSpec.from_json(pool_episode.spec_json)
    cands = uodm_candidates(spec, ByNameRanker())
    for o in spec.objects:
        if o.observability != "visible":
            assert cands[o.id][-1] == o.goal.receptacle_id and len(cands[o.id]) == len(spec.receptacles)


def test_pool_cache_is_read_back_and_evaluation_seeds_are_refused(tmp_path, pool_episode, monkeypatch):
    import mopor_maniskill.benchmark.generator as gen

    first = load_pool_episode("multi-10-po", MIN_TRAIN_EPISODE_SEED, 0, tmp_path, model=ByNameRanker())
    monkeypatch.setattr(gen, "generate_episode", lambda *a, **k: pytest.fail("regenerated a cached episode"))
    again = load_pool_episode("multi-10-po", MIN_TRAIN_EPISODE_SEED, 0, tmp_path)
    assert again == first == pool_episode
    with pytest.raises(ValueError, match="evaluation seeds"):
        load_pool_episode("multi-10-po", 53, 0, tmp_path)


# ---- ε-greedy Q rollouts beside the expert data -----------------------------------------------
def test_q_rollouts_follow_the_planner_at_zero_epsilon():
    data = collect_q_rollouts(ARGS, NearestPlanner(), range(3), 0)
    assert data.action and set(data.source) == {"q"}
    for s, a in zip(data.state, data.action):
        g = data.states[s]
        d = np.where(g.valid, g.d_agent, np.inf)
        assert d[a] == pytest.approx(d.min())  # nearest's choice, every step


def test_q_rollouts_explore_at_epsilon_one():
    args = TrainArgs(**{**ARGS.__dict__, "q_epsilon": (1.0, 1.0)})
    data = collect_q_rollouts(args, NearestPlanner(), range(3), 0)
    off = [np.where(data.states[s].valid, data.states[s].d_agent, np.inf)[a] > np.min(
        np.where(data.states[s].valid, data.states[s].d_agent, np.inf)) + 1e-9 for s, a in zip(data.state, data.action)]
    assert any(off)
    # another round draws other instances
    other = collect_q_rollouts(args, NearestPlanner(), range(3), 1)
    assert [g.n for g in other.states[:1]] != [g.n for g in data.states[:1]] or other.action != data.action


def test_mixed_data_keeps_every_transition_consistent():
    expert = collect_chunk(ARGS, range(2))
    net = DSGQNet(QNetConfig(hidden=8, layers=1, heads=1))
    q = collect_q_rollouts(ARGS, DSGCQLPlanner(net), range(2), 0)
    mixed = merge_transitions([expert, q])
    n_e = len(expert.action)
    assert mixed.source == ["expert"] * n_e + ["q"] * len(q.action)
    assert len(mixed.state) == len(mixed.action) == len(mixed.reward) == len(mixed.done) == len(mixed.source)
    for t in range(len(mixed.action)):
        s, nxt = mixed.state[t], mixed.next_state[t]
        assert 0 <= s < len(mixed.states)
        assert mixed.states[s].valid[mixed.action[t]]  # every recorded action was a valid one
        if nxt >= 0:
            assert s < nxt < len(mixed.states)
            assert (t < n_e) == (nxt < len(expert.states))  # no transition crosses the two sources


def test_checkpoint_keeps_its_node_layout(tmp_path):
    old = DSGQNet(QNetConfig(hidden=8, layers=1, heads=1), NODE_FEATURES_V1)
    net, _ = load_checkpoint(save_checkpoint(old, tmp_path / "v1.pt"))
    assert net.node_features == NODE_FEATURES_V1
    ck = torch.load(tmp_path / "v1.pt", weights_only=True)
    ck["node_features"] = [*NODE_FEATURES[:-1], "mystery"]
    torch.save(ck, tmp_path / "bad.pt")
    from mopor_maniskill.policies.planner.checkpoint import CheckpointError

    with pytest.raises(CheckpointError, match="node_features"):
        load_checkpoint(tmp_path / "bad.pt")


def test_table_metric_memoises_and_prices_unreachable_pairs_by_straight_line():
    from mopor_maniskill.policies.planner.episode_pool import TableMetric

    class Walls:
        calls = 0

        def pairwise(self, a, b):
            Walls.calls += len(a)
            d = 2.0 * np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
            d[(a[:, 0] > 9)[:, None] | (b[:, 0] > 9)[None, :]] = np.inf  # nothing beyond x = 9 is reached
            return d

    m = TableMetric(Walls())
    a = np.array([[0.0, 0.0], [3.0, 4.0]])
    b = np.array([[3.0, 4.0], [10.0, 0.0]])
    d = m.pairwise(a, b)
    assert d[0, 0] == pytest.approx(10.0) and d[1, 0] == 0.0
    assert d[0, 1] == pytest.approx(10.0)  # unreachable: the straight line, finite
    calls = Walls.calls
    assert np.array_equal(m.pairwise(b, a), d.T) and Walls.calls == calls  # known points: no new search
    assert m((0.0, 0.0), (3.0, 4.0)) == pytest.approx(10.0)
