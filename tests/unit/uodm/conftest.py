"""Shared fixtures for the UODM tests: one text encoder and one shipped model per session.

Markers: ``encoder`` (loads the MiniLM text encoder, a few seconds) and ``amt_data`` (reads the
Housekeep AMT CSV from ../shared; skipped when it is absent). Select with ``-m encoder`` or
leave them out with ``-m 'not encoder'``.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from mopor_maniskill.policies.uodm.data import read_amt
from mopor_maniskill.policies.uodm.encoder import TextEncoder
from mopor_maniskill.policies.uodm.model import SHIPPED_WEIGHTS, UODM

REPO = Path(__file__).resolve().parents[3]
AMT_CSV = REPO.parent / "shared" / "data" / "amt" / "amt_orr_trainval.csv"


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "encoder: loads the UODM text encoder (MiniLM, a few seconds)"
    )
    config.addinivalue_line("markers", "amt_data: reads ../shared/data/amt/amt_orr_trainval.csv")


@pytest.fixture(scope="session")
def amt_csv() -> Path:
    if not AMT_CSV.is_file():
        pytest.skip(
            f"Housekeep AMT CSV not found at {AMT_CSV} (it lives outside the repo, in ../shared)"
        )
    return AMT_CSV


@pytest.fixture(scope="session")
def amt_rows(amt_csv):
    return read_amt(amt_csv)


@pytest.fixture(scope="session")
def encoder():
    return TextEncoder(cache_dir=None)  # memory cache only: tests never write to ~/.cache


@pytest.fixture(scope="session")
def shipped_model(encoder):
    if not SHIPPED_WEIGHTS.is_file():
        pytest.fail(f"shipped UODM weights missing at {SHIPPED_WEIGHTS}")
    model = UODM.load(SHIPPED_WEIGHTS, cache_dir=None)
    model.encoder = encoder  # share the loaded transformer across tests
    return model
