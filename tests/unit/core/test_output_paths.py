"""Output-path checks name what is wrong before any work; atomic writes never leave half a file."""

from __future__ import annotations

import os

import pytest

from mopor_maniskill.core.output_paths import (
    OutputPathError,
    OutputProblem,
    atomic_write_text,
    atomic_write_with,
    check_output_dir,
    check_output_file,
)


@pytest.fixture
def tree(tmp_path):
    (tmp_path / "dir").mkdir()
    (tmp_path / "file").write_text("x")
    return tmp_path


@pytest.mark.parametrize(("check", "rel", "problem"), [
    (check_output_file, "dir", OutputProblem.IS_DIRECTORY),
    (check_output_file, "file/out.csv", OutputProblem.PARENT_NOT_DIRECTORY),
    (check_output_file, "file/deeper/out.csv", OutputProblem.PARENT_NOT_DIRECTORY),
    (check_output_dir, "file", OutputProblem.NOT_A_DIRECTORY),
    (check_output_dir, "file/sub", OutputProblem.PARENT_NOT_DIRECTORY),
])
def test_bad_paths_are_classified_and_nothing_is_created(tree, check, rel, problem):
    before = sorted(p.relative_to(tree) for p in tree.rglob("*"))
    with pytest.raises(OutputPathError) as e:
        check(tree / rel, "--out")
    assert e.value.problem is problem and e.value.path == tree / rel and e.value.option == "--out"
    assert sorted(p.relative_to(tree) for p in tree.rglob("*")) == before


@pytest.mark.parametrize(("check", "rel"), [
    (check_output_file, "file"), (check_output_file, "new.csv"), (check_output_file, "a/b/new.csv"),
    (check_output_dir, "dir"), (check_output_dir, "new"), (check_output_dir, "a/b/c"),
])
def test_good_paths_pass_and_nothing_is_created(tree, check, rel):
    assert check(tree / rel) == tree / rel
    assert not (tree / "a").exists() and not (tree / "new").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_a_read_only_folder_is_not_writable(tree):
    (tree / "dir").chmod(0o500)
    try:
        with pytest.raises(OutputPathError) as e:
            check_output_file(tree / "dir" / "out.csv")
        assert e.value.problem is OutputProblem.NOT_WRITABLE
    finally:
        (tree / "dir").chmod(0o700)


def test_atomic_write_keeps_the_old_file_when_the_write_fails(tmp_path, monkeypatch):
    path = tmp_path / "index.json"
    atomic_write_text(path, "old")

    def no_space(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", no_space)
    with pytest.raises(OSError):
        atomic_write_text(path, "new and longer")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["index.json"]  # no temp file left


def test_atomic_write_with_keeps_the_file_name_and_the_old_file_on_failure(tmp_path):
    path = tmp_path / "q.pt"
    seen = []

    def write(tmp):
        seen.append(tmp.name)
        tmp.write_text("v1")

    atomic_write_with(path, write)
    assert path.read_text() == "v1" and seen == ["q.pt"]

    def broken(tmp):
        tmp.write_text("half")
        raise RuntimeError("killed mid-save")

    with pytest.raises(RuntimeError):
        atomic_write_with(path, broken)
    assert path.read_text() == "v1" and [p.name for p in tmp_path.iterdir()] == ["q.pt"]
