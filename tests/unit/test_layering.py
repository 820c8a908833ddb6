"""Import layering: only ``mopor_maniskill.tasks`` loads the simulator (SAPIEN, ManiSkill).

``import mopor_maniskill`` is cheap, the simulator-free layers (core, perception, policies) never
load the simulator when imported, and neither do the simulator-free commands ``mopor uodm`` and
``mopor planner`` when they run. Each check runs in a fresh interpreter and reads its
``sys.modules`` at the end, so what the test process itself imported does not count.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

SIMULATOR = {"sapien", "mani_skill"}
SIMULATOR_FREE = ("mopor_maniskill.core", "mopor_maniskill.perception", "mopor_maniskill.policies")


def loaded_after(code: str, out_dir: Path) -> set[str]:
    """Top-level names in ``sys.modules`` after ``code`` ran in a fresh interpreter (which must
    exit cleanly)."""
    record = out_dir / "modules.json"
    script = textwrap.dedent(code) + textwrap.dedent(f"""
        import json as _json, sys as _sys
        with open({str(record)!r}, "w") as _f:
            _json.dump(sorted(_sys.modules), _f)
        """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=900, check=False,
                          cwd=out_dir)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    return {name.split(".")[0] for name in json.loads(record.read_text())}


def run_mopor(argv: list[str]) -> str:
    """Code that runs ``mopor ARGV`` in-process and fails unless it returns 0."""
    return f"""
        from mopor_maniskill.cli import main
        rc = main({argv!r})
        assert rc == 0, rc
        """


def test_importing_the_package_loads_nothing_heavy(tmp_path):
    loaded = loaded_after("import mopor_maniskill", tmp_path)
    assert loaded.isdisjoint(SIMULATOR | {"torch", "gymnasium"}), sorted(loaded & (SIMULATOR | {"torch", "gymnasium"}))


def test_simulator_free_layers_import_without_the_simulator(tmp_path):
    loaded = loaded_after(f"""
        import importlib, pkgutil
        for top in {SIMULATOR_FREE!r}:
            package = importlib.import_module(top)
            for info in pkgutil.walk_packages(package.__path__, top + "."):
                importlib.import_module(info.name)
        """, tmp_path)
    assert loaded.isdisjoint(SIMULATOR), sorted(loaded & SIMULATOR)
    assert "mopor_maniskill" in loaded


@pytest.mark.slow
def test_uodm_score_runs_without_the_simulator(tmp_path):
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("object,room,receptacle\nmug,kitchen,sink\nmug,bathroom,toilet\n")
    out = tmp_path / "scored.csv"
    loaded = loaded_after(run_mopor(["uodm", "score", "--pairs", str(pairs), "--out", str(out),
                                     "--no-disk-cache"]), tmp_path)
    assert out.is_file()
    assert loaded.isdisjoint(SIMULATOR), sorted(loaded & SIMULATOR)


@pytest.mark.slow
def test_planner_bench_runs_without_the_simulator(tmp_path):
    out = tmp_path / "bench.csv"
    loaded = loaded_after(run_mopor(["planner", "bench", "--objects", "5", "--episodes", "1",
                                     "--methods", "dsg-cql", "hp", "oracle", "--out", str(out)]), tmp_path)
    assert out.is_file()
    assert loaded.isdisjoint(SIMULATOR), sorted(loaded & SIMULATOR)
