"""``mopor demo`` with a bad option exits 2 with one line naming it, and writes nothing.

Simulator-free: the checks run before any episode is generated or env built; the episode
generator is replaced by one that fails, so a check that came too late shows up as that failure.
"""

from __future__ import annotations

import pytest

from mopor_maniskill.commands import demo as demo_cmd
from mopor_maniskill.core.output_paths import OutputPathError, OutputProblem


@pytest.fixture(autouse=True)
def no_work(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("an episode was generated: the options passed the checks")

    monkeypatch.setattr(demo_cmd, "generate_episode", refuse)


BAD = [
    (["--split", "multi-11-po"], "split"),
    (["--method", "teleport"], "method"),
    (["--method", "no_such_module:METHOD"], "method"),
    (["--index", "-1"], "index"),
    (["--seed", "-5"], "seed"),
    (["--camera", "0"], "camera"),
    (["--topdown-every", "-1"], "topdown_every"),
    (["--asset-tier", "fancy"], "asset_tier"),
]


@pytest.mark.parametrize(("argv", "option"), BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_option_exits_2_naming_it_and_writes_nothing(tmp_path, capsys, argv, option):
    out = tmp_path / "demo"
    assert demo_cmd.main(["--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and f"--{option.replace('_', '-')}" in err, err
    assert not out.exists()
    with pytest.raises(demo_cmd.DemoArgsError) as e:  # the library entry point refuses it too
        demo_cmd.run_demo(demo_cmd.DemoArgs(out=out, **{option: _value(argv)}), log=lambda *_: None)
    assert e.value.option == option
    assert not out.exists()


def _value(argv):
    v = argv[1]
    return int(v) if v.lstrip("-").isdigit() else v


def test_out_that_is_a_file_exits_2_and_keeps_the_file(tmp_path, capsys):
    a_file = tmp_path / "demo"
    a_file.write_text("keep me")
    for out in (a_file, a_file / "sub"):
        assert demo_cmd.main(["--out", str(out)]) == 2
        assert str(out) in capsys.readouterr().err
    assert a_file.read_text() == "keep me"
    with pytest.raises(OutputPathError) as e:
        demo_cmd.check_demo_args(demo_cmd.DemoArgs(out=a_file))
    assert e.value.problem is OutputProblem.NOT_A_DIRECTORY


def test_good_options_pass_the_checks(tmp_path):
    demo_cmd.check_demo_args(demo_cmd.DemoArgs(out=tmp_path / "demo"))
    demo_cmd.check_demo_args(demo_cmd.DemoArgs(out=tmp_path, split="single-room-5", method="oracle",
                                               index=3, asset_tier="real", topdown_every=20))
