"""The agent side reads the episode spec only through ``eval/privileged.py`` (docs/design.md,
"Agent side and skills"); the runtime check is ``tests/sim/test_agent_side.py``."""

from __future__ import annotations

import ast
from pathlib import Path

import mopor_maniskill

PKG = Path(mopor_maniskill.__file__).parent
AGENT_SIDE = ("eval/runner.py", "eval/resolution.py", "eval/searchers.py", "core/belief.py",
              "core/world_model.py", "core/planning.py", "core/agent_episode.py")
PRIVILEGED_CALLS = {"support_of", "surfaces_of", "object_box", "gt_boxes", "object_positions",
                    "goal_positions_now", "receptacle_contains", "from_episode"}
"""Functions and methods that read the spec's geometry or the simulator's object poses."""


def _tree(rel: str) -> ast.Module:
    return ast.parse((PKG / rel).read_text(), rel)


def _parents(tree: ast.AST) -> dict[ast.AST, ast.AST]:
    return {c: p for p in ast.walk(tree) for c in ast.iter_child_nodes(p)}


def _privileged_call(node: ast.AST | None) -> bool:
    """A call of ``privileged.<fn>(...)`` or ``Perceiver(...)`` (perception's own use of it)."""
    if not isinstance(node, ast.Call):
        return False
    f = node.func
    return (isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id == "privileged") or \
        (isinstance(f, ast.Name) and f.id == "Perceiver")


def spec_reads(rel: str) -> list[str]:
    """Where module ``rel`` reads the spec other than by handing it to ``privileged``."""
    tree = _tree(rel)
    parent = _parents(tree)
    out = []
    for node in ast.walk(tree):
        where = f"{rel}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Attribute) and node.attr == "spec":
            out.append(f"{where} .spec")
        if isinstance(node, ast.Attribute) and node.attr in PRIVILEGED_CALLS:
            out.append(f"{where} .{node.attr}")
        if isinstance(node, ast.Name) and node.id in PRIVILEGED_CALLS:
            out.append(f"{where} {node.id}")
        if isinstance(node, ast.ImportFrom):
            bad = [a.name for a in node.names if a.name in PRIVILEGED_CALLS]
            if bad:
                out.append(f"{where} imports {bad}")
        # the spec itself: `truth = self.u.episode_spec`, then only as an argument of privileged.*
        if (isinstance(node, ast.Attribute) and node.attr == "episode_spec") or \
                (isinstance(node, ast.Name) and node.id == "truth"):
            p = parent.get(node)
            ok = _privileged_call(p) or (isinstance(p, ast.Assign) and p.value is node and all(
                isinstance(t, ast.Name) and t.id == "truth" for t in p.targets))
            if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
                ok = True
            if not ok:
                out.append(f"{where} uses the spec ({ast.unparse(p) if p is not None else node.id})"[:160])
    return out


def test_agent_side_modules_read_the_spec_only_through_privileged():
    reads = [r for rel in AGENT_SIDE for r in spec_reads(rel)]
    assert reads == []


def test_the_check_finds_a_spec_read(tmp_path, monkeypatch):
    # the same check on code that reads the spec: it must report each read
    src = ("def f(self, oid):\n    truth = self.u.episode_spec\n    n = len(truth.objects)\n"
           "    g = self.ctx.spec.object(oid).goal\n    return privileged.step_limit(truth, n), support_of(self.env, oid)\n")
    fake = tmp_path / "eval" / "fake.py"
    fake.parent.mkdir()
    fake.write_text(src)
    monkeypatch.setattr(f"{__name__}.PKG", tmp_path)
    reads = spec_reads("eval/fake.py")
    assert any(":3 uses the spec" in r for r in reads)  # len(truth.objects)
    assert any(":4 .spec" in r for r in reads)
    assert any(":5 support_of" in r for r in reads)
    assert not any(":2 " in r for r in reads)  # the assignment itself, and the privileged call
