"""Bad inputs to ``mopor planner train`` and ``mopor planner bench``: exit 2 with one line that
names the option, before any work, and the shipped weights are never overwritten by default."""

from __future__ import annotations

import hashlib

import pytest
from mopor_maniskill.policies.planner import bench as bench_mod
from mopor_maniskill.policies.planner import train as train_mod
from mopor_maniskill.policies.planner.checkpoint import (
    DEFAULT_CHECKPOINT,
    CheckpointError,
    load_checkpoint,
)
from mopor_maniskill.policies.planner.cli import main as planner
from mopor_maniskill.policies.planner.train_args import (
    DEFAULT_OUT,
    TrainArgs,
    TrainArgsError,
    check_train_args,
)
from mopor_maniskill.policies.uodm.model import SHIPPED_WEIGHTS

from mopor_maniskill.core.output_paths import OutputPathError, OutputProblem


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def no_training(monkeypatch):
    def refuse(args):
        raise AssertionError("training started: the options passed the checks")

    monkeypatch.setattr(train_mod, "train", refuse)


@pytest.fixture
def no_benching(monkeypatch):
    def refuse(args, log=print):
        raise AssertionError("benchmark started: the options passed the checks")

    monkeypatch.setattr(bench_mod, "bench", refuse)


def one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# ---- planner train: --out ---------------------------------------------------------------------
def test_train_default_out_is_not_the_shipped_checkpoint():
    assert TrainArgs().out == DEFAULT_OUT
    assert not DEFAULT_OUT.is_absolute() and DEFAULT_OUT.parts[0] == "outputs"
    assert DEFAULT_OUT.absolute().resolve() != DEFAULT_CHECKPOINT.resolve()
    check_train_args(TrainArgs())  # the defaults pass


@pytest.mark.parametrize("spelling", ["plain", "dotted"])
def test_train_refuses_the_shipped_weights_without_the_flag(no_training, capsys, spelling):
    before = digest(DEFAULT_CHECKPOINT)
    out = DEFAULT_CHECKPOINT if spelling == "plain" else DEFAULT_CHECKPOINT.parent / ".." / "weights" / "dsg_cql.pt"
    assert planner(["train", "--out", str(out)]) == 2
    assert "--overwrite-shipped" in one_line(capsys.readouterr().err)
    assert digest(DEFAULT_CHECKPOINT) == before
    with pytest.raises(OutputPathError) as e:
        check_train_args(TrainArgs(out=out))
    assert e.value.problem is OutputProblem.SHIPPED


def test_overwrite_shipped_flag_allows_the_shipped_path():
    check_train_args(TrainArgs(out=DEFAULT_CHECKPOINT, overwrite_shipped=True))


def test_train_refuses_an_unwritable_out_before_collecting(tmp_path, no_training, capsys):
    (tmp_path / "a_dir").mkdir()
    (tmp_path / "a_file").write_text("x")
    for out, problem in ((tmp_path / "a_dir", OutputProblem.IS_DIRECTORY),
                         (tmp_path / "a_file" / "q.pt", OutputProblem.PARENT_NOT_DIRECTORY)):
        assert planner(["train", "--out", str(out)]) == 2
        assert str(out) in one_line(capsys.readouterr().err)
        with pytest.raises(OutputPathError) as e:
            check_train_args(TrainArgs(out=out))
        assert e.value.problem is problem


BAD_TRAIN = [
    ("--episodes", "0"), ("--updates", "-1"), ("--batch-size", "0"), ("--min-objects", "0"),
    ("--eval-episodes", "0"), ("--hidden", "0"), ("--threads", "0"), ("--chunk-episodes", "0"),
    ("--lr", "0"), ("--gamma", "1.5"), ("--tau", "0"), ("--alpha", "-1"), ("--max-minutes", "0"),
    ("--backend", "dask"),
]


@pytest.mark.parametrize(("option", "value"), BAD_TRAIN, ids=[f"{o}={v}" for o, v in BAD_TRAIN])
def test_train_bad_option_is_named_before_any_work(tmp_path, no_training, capsys, option, value):
    assert planner(["train", "--out", str(tmp_path / "q.pt"), option, value]) == 2
    assert option in one_line(capsys.readouterr().err)
    assert not (tmp_path / "q.pt").exists()


@pytest.mark.parametrize(("kwargs", "option"), [
    ({"min_objects": 10, "max_objects": 5}, "--max-objects"),
    ({"epsilon": (0.5, 0.1)}, "--epsilon"),
    ({"epsilon": (-0.1, 0.3)}, "--epsilon"),
    ({"behaviour_mix": (0.0, 0.0, 0.0, 0.0)}, "--behaviour-mix"),
    ({"behaviour_mix": (1.0, -0.5, 0.0, 0.5)}, "--behaviour-mix"),
    ({"q_epsilon": (0.5, 0.1)}, "--q-epsilon"),
    ({"q_rounds": -1}, "--q-rounds"),
    ({"expert_window": 13}, "--expert-window"),
    ({"pool_frac": 1.5}, "--pool-frac"),
    ({"pool_seed": 53}, "--pool-seed"),  # an evaluation seed: training episodes must not be drawn there
    ({"pool_seed": 4999}, "--pool-seed"),
    ({"pool_episodes": (3,)}, "--pool-episodes"),
    ({"pool_splits": ("multi-10-po", "no-such-split"), "pool_episodes": (1, 1)}, "--pool-splits"),
])
def test_train_inconsistent_options_are_named(kwargs, option):
    with pytest.raises(TrainArgsError) as e:
        check_train_args(TrainArgs(**kwargs))
    assert e.value.option == option


# ---- checkpoints that are not DSG-CQL checkpoints --------------------------------------------
def not_checkpoints(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("hello, not a checkpoint\n")
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(DEFAULT_CHECKPOINT.read_bytes()[:5000])
    return {"text": text, "empty": empty, "truncated": truncated, "uodm": SHIPPED_WEIGHTS}


def test_load_checkpoint_of_a_non_checkpoint_is_a_checkpoint_error(tmp_path):
    for name, path in not_checkpoints(tmp_path).items():
        with pytest.raises(CheckpointError) as e:
            load_checkpoint(path)
        assert str(path) in str(e.value), name
        assert "weights_only" not in str(e.value), name  # never advise an unsafe load


def test_bench_bad_checkpoint_exits_2_with_one_line(tmp_path, capsys):
    for name, path in {**not_checkpoints(tmp_path), "missing": tmp_path / "missing.pt"}.items():
        rc = planner(["bench", "--objects", "5", "--episodes", "1", "--methods", "dsg-cql", "hp",
                      "--checkpoint", str(path), "--out", str(tmp_path / "b.csv")])
        assert rc == 2, name
        line = one_line(capsys.readouterr().err)
        assert str(path) in line and "weights_only" not in line, name
        assert not (tmp_path / "b.csv").exists()


BAD_BENCH = [
    (["--methods", "dsg-cql", "teleport"], "--methods"),
    (["--objects", "0"], "--objects"),
    (["--objects", "5", "-3"], "--objects"),
    (["--episodes", "0"], "--episodes"),
    (["--oracle-time-limit-s", "0"], "--oracle-time-limit-s"),
]


@pytest.mark.parametrize(("argv", "option"), BAD_BENCH, ids=[" ".join(a) for a, _ in BAD_BENCH])
def test_bench_bad_option_exits_2_before_any_work(no_benching, capsys, argv, option):
    assert planner(["bench", *argv]) == 2
    assert option in one_line(capsys.readouterr().err)


def test_bench_unwritable_out_is_refused_before_benching(tmp_path, no_benching, capsys):
    (tmp_path / "a_file").write_text("x")
    for out in (tmp_path, tmp_path / "a_file" / "b.csv"):
        assert planner(["bench", "--objects", "5", "--episodes", "1", "--methods", "hp", "--out", str(out)]) == 2
        assert "--out" in one_line(capsys.readouterr().err)
