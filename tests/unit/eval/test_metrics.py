"""core.metrics: SRN, EOD, TTL and their edge cases (docs/design.md, "Metrics")."""

import math

import pytest

from mopor_maniskill.core.metrics import eod, srn, ttl


def test_srn_is_s_times_n_over_steps():
    assert srn(True, 10, 20) == pytest.approx(0.5)
    assert srn(True, 10, 10) == 1.0
    assert srn(1, 6, 8) == pytest.approx(0.75)


def test_srn_failure_is_zero_whatever_the_steps():
    assert srn(False, 10, 20) == 0.0
    assert srn(False, 10, 0) == 0.0


def test_srn_zero_steps_is_defined():
    # nothing had to move: the no-wasted-step value, never a ZeroDivisionError or inf
    assert srn(True, 0, 0) == 1.0
    assert srn(True, 4, 0) == 1.0


@pytest.mark.parametrize("args", [(True, -1, 3), (True, 3, -1), (True, 2.5, 3), (True, 3, True)])
def test_srn_rejects_bad_counts(args):
    with pytest.raises(ValueError):
        srn(*args)


def test_eod_ratio_and_nc():
    assert eod(4, 8) == pytest.approx(0.5)
    assert eod(0, 3) == 0.0
    assert math.isnan(eod(4, 0))  # the paper's NC
    assert math.isnan(eod(0, 0))
    with pytest.raises(ValueError):
        eod(-1, 2)


def test_ttl_only_for_successes():
    assert ttl(True, 37.5) == 37.5
    assert ttl(True, 0.0) == 0.0
    assert math.isnan(ttl(False, 37.5))
    assert math.isnan(ttl(False, math.nan))
    for bad in (-1.0, math.inf):
        with pytest.raises(ValueError):
            ttl(True, bad)
    with pytest.raises(ValueError):
        ttl(True, math.nan)


def test_core_metrics_imports_nothing_of_ours():
    import ast
    from pathlib import Path

    import mopor_maniskill.core.metrics as m

    tree = ast.parse(Path(m.__file__).read_text())
    mods = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    mods += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not [x for x in mods if x.startswith(("mopor_maniskill", "."))]
    assert all(n.level == 0 for n in ast.walk(tree) if isinstance(n, ast.ImportFrom))
