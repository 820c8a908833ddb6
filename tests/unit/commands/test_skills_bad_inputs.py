"""``mopor skills check|perception|recall`` refuse an unusable asset tier before any episode,
and ``recall --resume`` refuses rows made with other settings. Simulator-free: the episode
generator is replaced by one that fails, so a check that came too late shows up as that failure."""

from __future__ import annotations

import json

import pytest

from mopor_maniskill.commands import skills_check


@pytest.fixture(autouse=True)
def no_work(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("an episode was generated: the options passed the checks")

    monkeypatch.setattr(skills_check, "generate_episode", refuse)


@pytest.mark.parametrize("sub", ["check", "perception", "recall"])
def test_an_unknown_tier_exits_2_naming_the_flag(tmp_path, capsys, sub):
    extra = ["--out", str(tmp_path / "r")] if sub == "recall" else []
    assert skills_check.main([sub, "--asset-tier", "fancy", *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--asset-tier" in err[0] and "fancy" in err[0], err
    assert not (tmp_path / "r").exists()


def test_the_real_tier_without_its_sources_exits_2_with_the_install_step(tmp_path, capsys, monkeypatch):
    from mopor_maniskill.tasks.assets.real import library

    monkeypatch.setattr(library, "SH3D_FURNITURE_DIR", tmp_path / "no-furniture")
    assert skills_check.main(["check", "--asset-tier", "real", "--episodes", "1"]) == 2
    assert "sweethome3d-furniture" in capsys.readouterr().err


def test_recall_resume_with_another_tier_is_refused_and_keeps_the_rows(tmp_path, capsys):
    out = tmp_path / "recall"
    out.mkdir()
    (out / "settings.json").write_text(json.dumps(
        {"seed": 3, "method": "ours", "camera": 128, "asset_tier": "primitive"}))
    (out / "episodes.csv").write_text("kept\n")
    assert skills_check.main(["recall", "--out", str(out), "--seed", "3", "--asset-tier", "real", "--resume"]) == 2
    err = capsys.readouterr().err
    assert "--asset-tier primitive (this run: real)" in err, err
    assert (out / "episodes.csv").read_text() == "kept\n"
