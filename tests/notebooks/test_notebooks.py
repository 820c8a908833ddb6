"""Every notebook runs top to bottom (nbclient) with small settings injected into its settings cell.

The first code cell of each notebook is tagged ``parameters``; the test replaces its source with
small values (a one-room episode, a 64-96 px camera, a few steps) and checks that no cell failed
and that the outputs the notebook exists for are there. The kernel is this interpreter
(``sys.executable``), through a kernel spec written for the test, whatever kernels the machine
has installed.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

pytestmark = [pytest.mark.sim, pytest.mark.notebook, pytest.mark.slow]

NOTEBOOKS = Path(__file__).resolve().parents[2] / "notebooks"
KERNEL = "mopor-notebook-test"
CELL_TIMEOUT_S = 600


@pytest.fixture(scope="module")
def kernel_dir(tmp_path_factory):
    """A kernel spec that starts ``sys.executable -m ipykernel_launcher`` (the venv's python)."""
    root = tmp_path_factory.mktemp("jupyter")
    spec = root / "kernels" / KERNEL
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "mopor test kernel", "language": "python"}))
    return root


def _run(name: str, settings: str, kernel_dir: Path, monkeypatch, cwd: Path):
    """Execute notebook ``name`` with its settings cell replaced by ``settings``; returns it."""
    monkeypatch.setenv("JUPYTER_PATH", str(kernel_dir))
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert "parameters" in code[0].metadata.get("tags", []), f"{name}: the first code cell must be the settings"
    code[0].source = settings
    # coalesce_streams: the kernel flushes stdout on a timer, so one print() can arrive as two
    # stream outputs ("navigate:" and " True ..."); merged, a printed line is one line again
    client = nbclient.NotebookClient(nb, kernel_name=KERNEL, timeout=CELL_TIMEOUT_S, coalesce_streams=True,
                                     resources={"metadata": {"path": str(cwd)}})
    client.execute()  # raises CellExecutionError on the first failing cell
    return nb


def _outputs(nb, kind: str) -> list:
    return [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == kind]


def _text(nb) -> str:
    parts = []
    for c in nb.cells:
        for o in c.get("outputs", []) if c.cell_type == "code" else ():
            if o.output_type == "stream":
                parts.append(o.text)
            elif "data" in o and "text/plain" in o.data:
                parts.append(o.data["text/plain"])
    return "\n".join(parts)


def _images(nb) -> int:
    return sum("image/png" in o.get("data", {}) for o in _outputs(nb, "display_data") + _outputs(nb, "execute_result"))


def test_committed_without_outputs():
    for path in sorted(NOTEBOOKS.glob("*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        for c in nb.cells:
            if c.cell_type == "code":
                assert not c.outputs and c.execution_count is None, f"{path.name} was committed with outputs"


def test_01_quickstart(kernel_dir, monkeypatch, tmp_path):
    nb = _run("01_quickstart.ipynb", 'SPLIT = "multi-10-fo"\nSEED = 0\nINDEX = 0\nCAMERA = 96\n'
              'ASSET_TIER = "primitive"\n', kernel_dir, monkeypatch, tmp_path)
    text = _text(nb)
    assert _images(nb) >= 5  # ego views (3 times), map, rendered top-down view
    said = [ln for ln in text.splitlines() if ln.startswith(("navigate:", "open:"))]
    assert any(ln.startswith("navigate: True") for ln in said), said
    assert any(ln.startswith("open: True") for ln in said), said
    line = next(ln for ln in text.splitlines() if ln.startswith("seen inside after opening:"))
    assert line.split(":", 1)[1].strip() not in ("[]", ""), line  # the fridge's content became visible
    assert "hidden before opening: True" in text


def test_02_task_planner(kernel_dir, monkeypatch, tmp_path):
    nb = _run("02_task_planner.ipynb", 'SPLIT = "single-room-5"\nSEED = 11\nINDEX = 0\nMETHOD = "ours"\n'
              "CAMERA = 128\nMAX_STEPS = 3\nDRAW_EVERY_STEP = True\n", kernel_dir, monkeypatch, tmp_path)
    text = _text(nb)
    assert "unseen: " in text and "action:" in text
    assert _images(nb) >= 7  # goal/current, first view, resolution, DSG, first step, later steps, whole path
    html = "\n".join(o.data.get("text/html", "") for o in _outputs(nb, "execute_result"))
    assert "receptacle" in html and "score" in html  # UODM's ranked guesses
    assert "buffer_for" in html and "case" in html  # the collision resolution table
    assert "agent_to_source_m" in html  # the DSG table
    assert "steps: " in text and "success:" in text


def test_03_benchmark(kernel_dir, monkeypatch, tmp_path):
    out = tmp_path / "eval"
    nb = _run("03_benchmark.ipynb", f'METHODS = ("oracle",)\nSPLITS = ("single-room-5",)\nEPISODES = 1\n'
              f'SEED = 11\nCAMERA = 128\nWORKERS = 1\nOUT = "{out}"\n', kernel_dir, monkeypatch, tmp_path)
    for f in ("episodes.csv", "summary.md", "summary.csv", "ttl_vs_objects.png", "run.json"):
        assert (out / f).exists(), f
    md = "\n".join(o.data.get("text/markdown", "") for o in _outputs(nb, "display_data"))
    assert "SRN" in md and "TTL" in md
    assert _images(nb) >= 1
    assert "single-room-5-s11-0000" in _text(nb) + "\n".join(
        o.data.get("text/html", "") for o in _outputs(nb, "execute_result"))
