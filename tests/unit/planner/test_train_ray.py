"""Behaviour-data generation of ``mopor planner train``: chunked and on Ray == local."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from mopor_maniskill.policies.planner.data import (
    Transitions,
    collect_chunk,
    episode_chunks,
    merge_transitions,
)
from mopor_maniskill.policies.planner.train import collect, train
from mopor_maniskill.policies.planner.train_args import TrainArgs

from mopor_maniskill.cli import main as mopor

SMALL = TrainArgs(seed=3, episodes=6, min_objects=4, max_objects=7, chunk_episodes=6, pool_frac=0.0, q_episodes=2)


def assert_same(a: Transitions, b: Transitions) -> None:
    assert (a.state, a.action, a.next_state, a.done) == (b.state, b.action, b.next_state, b.done)
    assert np.allclose(a.reward, b.reward, rtol=0, atol=0)
    assert len(a.states) == len(b.states)
    for ga, gb in zip(a.states, b.states, strict=True):
        assert ga.object_ids == gb.object_ids
        for f in ("x", "d_agent", "carry", "d_goal_src", "valid"):
            assert np.array_equal(getattr(ga, f), getattr(gb, f)), f


def test_chunking_does_not_change_the_data():
    whole = collect(SMALL, log=lambda m: None)
    assert len(whole.action) > 0 and whole.next_state.count(-1) == sum(whole.done)
    pieces = collect(TrainArgs(**{**SMALL.__dict__, "chunk_episodes": 1}), log=lambda m: None)
    assert_same(whole, pieces)
    # out of order generation, merged in episode order
    chunks = episode_chunks(SMALL.episodes, 4)
    assert [list(c) for c in chunks] == [[0, 1, 2, 3], [4, 5]]
    assert_same(whole, merge_transitions([collect_chunk(SMALL, c) for c in chunks]))
    assert all(0 <= i < len(whole.states) for i in whole.state)


def test_seed_changes_the_data():
    a = collect(SMALL, log=lambda m: None)
    b = collect(TrainArgs(**{**SMALL.__dict__, "seed": 4}), log=lambda m: None)
    assert a.action != b.action or len(a.states) != len(b.states)


@pytest.mark.ray
def test_ray_generation_equals_local():
    ray = pytest.importorskip("ray")
    local = collect(SMALL, log=lambda m: None)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        lines: list[str] = []
        remote = collect(TrainArgs(**{**SMALL.__dict__, "backend": "ray", "chunk_episodes": 2}),
                         log=lines.append)
    finally:
        ray.shutdown()
    assert_same(local, remote)
    assert lines and "chunks=3/3" in lines[-1]


def test_missing_ray_and_unknown_backend(monkeypatch):
    with pytest.raises(ValueError, match="unknown backend"):
        collect(TrainArgs(**{**SMALL.__dict__, "backend": "dask"}))
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ImportError, match=r"pip install -e '\.\[ray\]'"):
        collect(TrainArgs(**{**SMALL.__dict__, "backend": "ray"}))


def test_tiny_training_run(tmp_path):
    meta = train(TrainArgs(**{**SMALL.__dict__, "episodes": 3, "updates": 3, "batch_size": 4,
                              "eval_episodes": 1, "log_every": 1, "out": tmp_path / "q.pt"}))
    assert (tmp_path / "q.pt").is_file() and meta["updates_done"] == 3 and meta["transitions"] > 0
    # two rounds of Q rollouts (after updates 1 and 2) joined the expert data
    assert meta["transitions_by_source"]["expert"] > 0 and meta["transitions_by_source"]["q"] > 0
    assert meta["transitions"] == sum(meta["transitions_by_source"].values())


def test_cli_without_ray_says_how_to_install(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)
    rc = mopor(["planner", "train", "--backend", "ray", "--episodes", "2", "--out", str(tmp_path / "q.pt")])
    assert rc == 2 and "pip install -e '.[ray]'" in capsys.readouterr().err
    assert not (tmp_path / "q.pt").exists()
