"""Bad inputs to ``mopor generate`` exit 2 before anything is written; a run that fails or is
interrupted part-way keeps every episode it made (each is written as soon as it is made) and
writes ``index.json`` only when the run is whole."""

from __future__ import annotations

import json

import pytest

from mopor_maniskill.benchmark.generator import GenerationError
from mopor_maniskill.commands import generate as generate_cmd


@pytest.fixture
def no_generation(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("an episode was generated: the options passed the checks")

    monkeypatch.setattr(generate_cmd, "generate_episode", refuse)


BAD = [
    (["--count", "0"], "count"),
    (["--count", "-3"], "count"),
    (["--seed", "-1"], "seed"),
    (["--objects", "0", "--visible", "0", "--po", "0"], "objects"),
    (["--rooms", "0"], "rooms"),
    (["--po", "-2", "--visible", "8"], "po"),
    (["--swap-pairs", "-1"], "swap_pairs"),
    (["--blocked", "-1"], "blocked"),
]


@pytest.mark.parametrize(("argv", "option"), BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_count_exits_2_and_writes_nothing(tmp_path, no_generation, capsys, argv, option):
    out = tmp_path / "out"
    assert generate_cmd.main(["--split", "single-room-5", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and f"--{option.replace('_', '-')}" in err
    assert not out.exists()
    with pytest.raises(generate_cmd.GenerateArgsError) as e:
        generate_cmd.check_args(generate_cmd.GenerateArgs(split="single-room-5", out=out,
                                                           **_kwargs(argv)))
    assert e.value.option == option


def _kwargs(argv):
    it = iter(argv)
    return {k.removeprefix("--").replace("-", "_"): int(v) for k, v in zip(it, it)}


def test_out_that_cannot_be_a_folder_exits_2_before_generating(tmp_path, no_generation, capsys):
    a_file = tmp_path / "a_file"
    a_file.write_text("keep me")
    for out in (a_file, a_file / "episodes"):
        assert generate_cmd.main(["--split", "single-room-5", "--count", "1", "--out", str(out)]) == 2
        assert str(out) in capsys.readouterr().err
    assert a_file.read_text() == "keep me"


def _fail_after(monkeypatch, n_ok: int, exc: BaseException):
    real = generate_cmd.generate_episode

    def flaky(split, seed, index, *a, **k):
        if index >= n_ok:
            raise exc
        return real(split, seed, index, *a, **k)

    monkeypatch.setattr(generate_cmd, "generate_episode", flaky)


@pytest.mark.parametrize(("exc", "rc"), [(GenerationError("no layout fits"), 1), (KeyboardInterrupt(), 130)],
                         ids=["generation-error", "interrupt"])
def test_a_run_stopped_part_way_keeps_what_it_made(tmp_path, monkeypatch, capsys, exc, rc):
    out = tmp_path / "out"
    out.mkdir()
    (out / "index.json").write_text('{"count": 99}')  # from an earlier run: it would describe other files
    _fail_after(monkeypatch, 2, exc)
    assert generate_cmd.main(["--split", "single-room-5", "--count", "4", "--seed", "3", "--out", str(out)]) == rc
    names = sorted(p.name for p in out.iterdir())
    assert names == ["single-room-5-s3-0000.json", "single-room-5-s3-0001.json"]
    for name in names:  # each one whole
        assert json.loads((out / name).read_text())["episode_id"] == name.removesuffix(".json")
    assert "kept" in capsys.readouterr().err


def test_first_episode_failing_writes_nothing(tmp_path, monkeypatch, capsys):
    _fail_after(monkeypatch, 0, GenerationError("no layout fits"))
    out = tmp_path / "out"
    assert generate_cmd.main(["--split", "single-room-5", "--count", "2", "--out", str(out)]) == 1
    assert not out.exists()


def test_index_is_written_last_and_whole(tmp_path, monkeypatch):
    order = []
    real = generate_cmd.atomic_write_text

    def record(path, text):
        order.append(path.name)
        return real(path, text)

    monkeypatch.setattr(generate_cmd, "atomic_write_text", record)
    out = tmp_path / "out"
    assert generate_cmd.main(["--split", "single-room-5", "--count", "2", "--seed", "3", "--out", str(out)]) == 0
    assert order == ["single-room-5-s3-0000.json", "single-room-5-s3-0001.json", "index.json"]
    index = json.loads((out / "index.json").read_text())
    assert index["count"] == 2 and [e["file"] for e in index["episodes"]] == order[:2]
    assert sorted(p.name for p in out.iterdir()) == sorted(order)  # no temp file left behind
