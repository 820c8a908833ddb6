"""The wheel must contain every subpackage: the explicit `packages` list matches the folders."""

from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[2]
MAPPING = {"mopor_maniskill": ROOT / "mopor_maniskill", "mopor_maniskill.tasks": ROOT / "tasks",
           "mopor_maniskill.policies": ROOT / "policies"}


def _packages_on_disk() -> set[str]:
    found = set()
    for prefix, folder in MAPPING.items():
        for init in folder.rglob("__init__.py"):
            rel = init.parent.relative_to(folder)
            if "__pycache__" in rel.parts:
                continue
            name = prefix if rel == Path(".") else prefix + "." + ".".join(rel.parts)
            found.add(name)
    return found


def test_package_list_matches_folders():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(cfg["packages"])
    on_disk = _packages_on_disk()
    assert on_disk - listed == set(), f"folders missing from pyproject packages: {sorted(on_disk - listed)}"
    assert listed - on_disk == set(), f"packages listed but not on disk: {sorted(listed - on_disk)}"
    assert cfg["package-dir"] == {"mopor_maniskill": "mopor_maniskill", "mopor_maniskill.tasks": "tasks",
                                  "mopor_maniskill.policies": "policies"}


def test_no_bare_top_level_modules_installed():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert all(p == "mopor_maniskill" or p.startswith("mopor_maniskill.") for p in cfg["packages"])


def test_policies_never_import_the_simulator():
    bad = []
    for py in (ROOT / "policies").rglob("*.py"):
        for line in py.read_text().splitlines():
            s = line.strip()
            if s.startswith(("import ", "from ")) and any(
                    m in s.split()[1] for m in ("sapien", "mani_skill", "mopor_maniskill.tasks")):
                bad.append(f"{py.relative_to(ROOT)}: {s}")
    assert bad == []


def test_tasks_never_import_policies():
    bad = []
    for py in (ROOT / "tasks").rglob("*.py"):
        for line in py.read_text().splitlines():
            s = line.strip()
            if s.startswith(("import ", "from ")) and "policies" in s.split()[1]:
                bad.append(f"{py.relative_to(ROOT)}: {s}")
    assert bad == []


def test_core_imports_nothing_above_it():
    bad = []
    for py in (ROOT / "mopor_maniskill" / "core").rglob("*.py"):
        for line in py.read_text().splitlines():
            s = line.strip()
            if s.startswith(("import ", "from ")):
                mod = s.split()[1]
                if mod.startswith("mopor_maniskill.") and not mod.startswith("mopor_maniskill.core") or \
                        mod.split(".")[0] in ("sapien", "mani_skill", "torch"):
                    bad.append(f"{py.relative_to(ROOT)}: {s}")
    assert bad == []
