"""Methods of a user's own, named as module:ATTRIBUTE: found, or one clear error before any work."""

from __future__ import annotations

import sys
import types
from pathlib import Path

import pytest

from mopor_maniskill.eval.driver import EvalRun, build_tasks
from mopor_maniskill.eval.methods import Method, MethodError, get_method
from mopor_maniskill.eval.searchers import ReceptacleSearch, make_searcher


@pytest.fixture
def plugin(monkeypatch):
    mod = types.ModuleType("my_methods")

    class Nearest(ReceptacleSearch):
        def rank(self, episode, oid, left):
            return [(r, 0.0) for r in left]

    mod.Nearest = Nearest
    mod.GOOD = Method("good", "gt", "my_methods:Nearest", "nearest", "a user's method")
    mod.TYPO = Method("typo", "gt", "nearest-frist", "nearest", "a misspelt strategy")
    mod.NOT_A_METHOD = 3
    monkeypatch.setitem(sys.modules, "my_methods", mod)
    return mod


def test_a_method_named_by_module_and_attribute_is_found_and_builds_its_strategy(plugin):
    m = get_method("my_methods:GOOD")
    assert m is plugin.GOOD
    assert isinstance(make_searcher(m.search), plugin.Nearest)


@pytest.mark.parametrize("name, words", [("my_methods:NOT_A_METHOD", "not a Method"),
                                         ("my_methods:MISSING", "no attribute"),
                                         ("no_such_module_xyz:X", "cannot import"),
                                         ("ours-typo", "unknown method")])
def test_a_bad_method_name_says_what_is_wrong(plugin, name, words):
    with pytest.raises(MethodError, match=words):
        get_method(name)


def test_an_unknown_search_strategy_fails_before_any_task_is_built(plugin, tmp_path: Path):
    run = EvalRun(("my_methods:TYPO",), ("multi-10-po",), 1, 0, tmp_path / "out")
    with pytest.raises(MethodError, match="unknown search strategy 'nearest-frist'"):
        build_tasks(run)
    assert not (tmp_path / "out").exists()
