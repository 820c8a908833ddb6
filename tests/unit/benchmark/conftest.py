"""Shared fixtures of the benchmark-script tests: the scripts under benchmarks/ are not a package."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture
def bench():
    """``bench(name)``: the module ``benchmarks/<name>.py``, freshly loaded."""
    def load(name: str):
        spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod
    return load
