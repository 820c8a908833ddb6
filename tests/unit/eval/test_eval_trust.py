"""``mopor eval`` results a user can trust: a bad argument or a resume with other settings stops
before anything is written (exit 2, one line); a run whose every row failed for an internal
error exits 1 with its rows written; result files get the usual file mode.

The episodes are stand-ins (``mopor_eval_fakes``, put in place of ``run_task``): no simulator.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import stat
from pathlib import Path

import pytest
from mopor_eval_fakes import env_failed_but_index, env_failed_row, fake_row, step_limit_row

from mopor_maniskill.cli import main as mopor
from mopor_maniskill.eval import driver
from mopor_maniskill.eval.backends import failed_row
from mopor_maniskill.eval.driver import EvalRun, EvalRunError, internal_failure, run_eval
from mopor_maniskill.eval.results import read_rows, rewrite
from mopor_maniskill.eval.task import EvalConfig, EvalTask, config_hash

SPLIT = "multi-10-po"


@pytest.fixture
def episodes(monkeypatch):
    """``run_task`` replaced by a stand-in; call with the function to use (``fake_row`` first)."""
    def use(fn=fake_row):
        monkeypatch.setattr(driver, "run_task", fn)
    use()
    return use


def _args(out: Path, *extra: str, episodes: int = 1, seed: int = 7, methods=("ours", "oracle"),
          splits=(SPLIT,)) -> list[str]:
    return ["eval", "--methods", *methods, "--split", *splits, "--episodes", str(episodes), "--seed", str(seed),
            "--workers", "0", "--no-progress", "--out", str(out), *extra]


def _snapshot(root: Path) -> dict:
    """Every path under ``root`` with its bytes, mode and mtime (None: ``root`` does not exist)."""
    if not root.exists():
        return None
    if root.is_file():
        st = root.stat()
        return {".": (root.read_bytes(), st.st_mode, st.st_mtime_ns)}
    out = {}
    for p in sorted(root.rglob("*")):
        st = p.stat()
        out[str(p.relative_to(root))] = (p.read_bytes() if p.is_file() else None, st.st_mode, st.st_mtime_ns)
    return out


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    return lines[0]


# ------------------------------------------------------------------------------------ bad arguments


BAD_ARGS = [  # (extra arguments, the flag the message must name)
    (["--split", "no-such-split"], "--split"),
    (["--split", SPLIT, SPLIT], "--split"),
    (["--methods", "no-such-method"], "--methods"),
    (["--episodes", "0"], "--episodes"),
    (["--episodes", "-1"], "--episodes"),
    (["--workers", "-1"], "--workers"),
    (["--max-retries", "-1"], "--max-retries"),
    (["--camera", "0"], "--camera"),
    (["--miss-rate", "1.5"], "--miss-rate"),
    (["--confusion-rate", "-0.1"], "--confusion-rate"),
    (["--shard", "2/2"], "--shard"),
    (["--backend", "dask"], "backend"),
    (["--maps", "oracle"], "--maps"),
    (["--asset-tier", "fancy"], "--asset-tier"),
]


@pytest.mark.parametrize("extra, flag", BAD_ARGS, ids=[" ".join(a) or "empty" for a, _ in BAD_ARGS])
def test_a_bad_argument_is_one_line_exit_2_and_leaves_nothing(episodes, tmp_path, capsys, extra, flag):
    out = tmp_path / "run"
    assert mopor(_args(out, *extra)) == 2
    assert flag in _one_line(capsys.readouterr().err)
    assert not out.exists()


@pytest.mark.parametrize("methods, splits, flag", [
    ((), (SPLIT,), "--methods"), (("oracle", "oracle"), (SPLIT,), "--methods"), (("oracle",), (), "--split")])
def test_no_or_repeated_names_are_one_line_exit_2_and_leave_nothing(episodes, tmp_path, capsys, methods, splits,
                                                                     flag):
    out = tmp_path / "run"
    assert mopor(_args(out, methods=methods, splits=splits)) == 2
    assert flag in _one_line(capsys.readouterr().err)
    assert not out.exists()


def test_workers_0_runs_in_this_process(episodes, tmp_path):
    assert mopor(_args(tmp_path / "run", "--workers", "0")) == 0
    assert len(read_rows(tmp_path / "run" / "episodes.csv")) == 2


def test_out_an_existing_file_is_refused_and_kept(episodes, tmp_path, capsys):
    out = tmp_path / "results"
    out.write_text("not a folder\n")
    before = _snapshot(out)
    assert mopor(_args(out)) == 2
    assert "--out" in _one_line(capsys.readouterr().err)
    assert _snapshot(out) == before


def test_out_under_a_file_is_unwritable_even_for_root(episodes, tmp_path, capsys):
    (tmp_path / "file").write_text("x\n")
    before = _snapshot(tmp_path)
    assert mopor(_args(tmp_path / "file" / "sub" / "run")) == 2
    assert "--out" in _one_line(capsys.readouterr().err)
    assert _snapshot(tmp_path) == before


def _unmakeable_dir() -> Path:
    """A folder no one here can create although ``os.access`` says its parent is writable
    (sysfs refuses mkdir even to root), or skip."""
    sys_root = Path("/sys")
    if not (sys_root.is_dir() and os.access(sys_root, os.W_OK)):
        pytest.skip("needs a writable-looking /sys")
    probe = sys_root / f"mopor-eval-probe-{os.getpid()}"
    try:
        probe.mkdir()
    except OSError:
        return probe
    probe.rmdir()
    pytest.skip("mkdir in /sys works here")


def test_out_where_no_folder_can_be_made_is_refused_by_trying(episodes, capsys):
    top = _unmakeable_dir()
    assert mopor(_args(top / "sub" / "run")) == 2
    assert "--out" in _one_line(capsys.readouterr().err)
    assert not top.exists()


def test_an_unwritable_out_folder_is_refused(episodes, tmp_path, capsys):
    if os.geteuid() == 0:
        pytest.skip("root writes through chmod (see test_out_under_a_file_is_unwritable_even_for_root)")
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    try:
        assert mopor(_args(d / "run")) == 2
        assert "--out" in _one_line(capsys.readouterr().err)
        assert list(d.iterdir()) == []
    finally:
        d.chmod(0o700)


def test_run_eval_refuses_duplicate_or_no_methods_before_writing(tmp_path):
    for methods in (("oracle", "oracle"), ()):
        run = EvalRun(methods, (SPLIT,), 1, 7, tmp_path / "run", EvalConfig(camera=64), workers=0, progress=False)
        with pytest.raises(EvalRunError, match="--methods"):
            run_eval(run, fn=fake_row)
    assert not (tmp_path / "run").exists()


# ------------------------------------------------------------------------------------ resume


@pytest.mark.parametrize("changed, seed, flags", [
    (["--camera", "64"], 7, ["--camera"]),
    (["--miss-rate", "0.1"], 7, ["--miss-rate"]),
    (["--confusion-rate", "0.2"], 7, ["--confusion-rate"]),
    (["--maps", "perceived"], 7, ["--maps"]),
    (["--asset-tier", "real"], 7, ["--asset-tier"]),
    ([], 8, ["--seed"]),
    (["--camera", "96"], 9, ["--camera", "--seed"]),
])
def test_resume_with_other_settings_is_refused_and_changes_nothing(episodes, tmp_path, capsys, changed, seed,
                                                                   flags):
    out = tmp_path / "run"
    assert mopor(_args(out)) == 0
    capsys.readouterr()
    before = _snapshot(out)
    assert mopor(_args(out, "--resume", *changed, episodes=2, seed=seed)) == 2
    line = _one_line(capsys.readouterr().err)
    assert all(f in line for f in flags), line
    assert _snapshot(out) == before


def test_the_asset_tier_is_in_the_run_json_and_the_hash(episodes, tmp_path):
    out = tmp_path / "run"
    assert mopor(_args(out, "--asset-tier", "real")) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["config"]["eval_config"]["asset_tier"] == "real"
    assert {r.config_hash for r in read_rows(out / "episodes.csv")} == {config_hash(EvalConfig(asset_tier="real"))}
    assert config_hash(EvalConfig(asset_tier="real")) != config_hash(EvalConfig())


def test_the_real_tier_without_its_sources_stops_before_any_row(episodes, tmp_path, capsys, monkeypatch):
    from mopor_maniskill.tasks.assets.real import library

    monkeypatch.setattr(library, "SH3D_FURNITURE_DIR", tmp_path / "no-furniture")
    out = tmp_path / "run"
    assert mopor(_args(out, "--asset-tier", "real")) == 2
    line = _one_line(capsys.readouterr().err)
    assert "--asset-tier real" in line and "sweethome3d-furniture" in line, line
    assert not out.exists()


def test_privileged_maps_hash_as_before_the_setting_existed():
    before = EvalConfig().to_dict()
    for k in ("video_dir", "navigation", "maps"):  # the fields a run before the choices hashed without
        before.pop(k)
    assert config_hash(EvalConfig(maps="privileged")) == hashlib.sha1(
        json.dumps(before, sort_keys=True).encode()).hexdigest()[:10]
    assert config_hash(EvalConfig(maps="perceived")) != config_hash(EvalConfig())


def test_resume_without_run_json_is_checked_by_the_rows_config_hash(episodes, tmp_path, capsys):
    out = tmp_path / "run"
    assert mopor(_args(out)) == 0
    (out / "run.json").unlink()
    capsys.readouterr()
    before = _snapshot(out)
    assert mopor(_args(out, "--resume", "--camera", "64")) == 2
    assert "config_hash" in _one_line(capsys.readouterr().err)
    assert _snapshot(out) == before


def test_resume_may_add_methods_splits_and_episodes_and_keeps_the_history(episodes, tmp_path):
    out = tmp_path / "run"
    assert mopor(_args(out)) == 0
    assert mopor(_args(out, "--resume", "--video", episodes=2, methods=("ours", "oracle", "ours-gt"),
                       splits=(SPLIT, "single-room-5"))) == 0  # where videos go is not a setting of the numbers
    rows = read_rows(out / "episodes.csv")
    assert len(rows) == len({r.key for r in rows}) == 2 * 2 * 3
    meta = json.loads((out / "run.json").read_text())
    assert meta["config"]["methods"] == ["ours", "oracle", "ours-gt"]
    assert [r["config"]["methods"] for r in meta["earlier_runs"]] == [["ours", "oracle"]]


# ------------------------------------------------------------------------------------ all rows failed


def test_a_run_whose_every_row_failed_for_one_internal_error_exits_1_with_its_rows(episodes, tmp_path, capsys):
    episodes(env_failed_row)
    out = tmp_path / "run"
    assert mopor(_args(out, episodes=2)) == 1
    line = _one_line(capsys.readouterr().err)
    assert "env_failed" in line and "BadZipFile" in line and "x4" in line, line
    rows = read_rows(out / "episodes.csv")
    assert len(rows) == 4 and all(internal_failure(r) == "env_failed" for r in rows)
    assert (out / "summary.csv").exists()


@pytest.mark.parametrize("fn", [env_failed_but_index.__name__, step_limit_row.__name__])
def test_a_run_with_a_success_or_only_method_failures_exits_0(episodes, tmp_path, fn):
    episodes(functools.partial(env_failed_but_index, 1) if fn == "env_failed_but_index" else step_limit_row)
    assert mopor(_args(tmp_path / "run", episodes=2)) == 0


def test_internal_failure_keys_on_the_code():
    t = EvalTask(SPLIT, 7, 0, "ours")
    assert internal_failure(failed_row(t, "worker process killed by SIGKILL")) == "worker_failed"
    assert internal_failure(env_failed_row(t)) == "env_failed"
    assert internal_failure(step_limit_row(t)) is None
    assert internal_failure(fake_row(t)) is None


# ------------------------------------------------------------------------------------ file modes


@pytest.mark.parametrize("mask", [0o022, 0o027])
def test_result_files_get_the_umask_mode(episodes, tmp_path, mask):
    old = os.umask(mask)
    try:
        out = tmp_path / "run"
        assert mopor(_args(out)) == 0
        rewrite(tmp_path / "merged.csv", read_rows(out / "episodes.csv"))
    finally:
        os.umask(old)
    want = 0o666 & ~mask
    modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in [*out.iterdir(), tmp_path / "merged.csv"]}
    assert modes == dict.fromkeys(modes, want), {k: oct(v) for k, v in modes.items()}
    assert "episodes.csv" in modes
