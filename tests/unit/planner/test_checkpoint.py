"""Checkpoint round trip; wrong version, format or shapes give a clear error."""

import pytest
import torch
from mopor_maniskill.policies.planner.checkpoint import (
    DEFAULT_CHECKPOINT,
    CheckpointError,
    load_checkpoint,
    save_checkpoint,
)
from mopor_maniskill.policies.planner.gnn import DSGQNet, QNetConfig


def test_round_trip(tmp_path):
    net = DSGQNet(QNetConfig(hidden=16, layers=1, heads=1))
    p = save_checkpoint(net, tmp_path / "ck.pt", {"note": "x"})
    loaded, meta = load_checkpoint(p)
    assert meta == {"note": "x"}
    for a, b in zip(net.state_dict().values(), loaded.state_dict().values()):
        assert torch.equal(a, b)


def test_wrong_version_format_and_shape(tmp_path):
    net = DSGQNet(QNetConfig(hidden=16, layers=1, heads=1))
    p = save_checkpoint(net, tmp_path / "ck.pt")
    ck = torch.load(p, weights_only=True)
    ck["version"] = 999
    torch.save(ck, tmp_path / "v.pt")
    with pytest.raises(CheckpointError, match="version 999"):
        load_checkpoint(tmp_path / "v.pt")
    ck["version"], ck["format"] = 1, "something-else"
    torch.save(ck, tmp_path / "f.pt")
    with pytest.raises(CheckpointError, match="format"):
        load_checkpoint(tmp_path / "f.pt")
    ck["format"], ck["config"] = "mopor-dsg-cql", {"hidden": 32, "layers": 1, "heads": 1}
    torch.save(ck, tmp_path / "s.pt")
    with pytest.raises(CheckpointError, match="shapes"):
        load_checkpoint(tmp_path / "s.pt")
    with pytest.raises(CheckpointError, match="no such checkpoint"):
        load_checkpoint(tmp_path / "missing.pt")


def test_shipped_checkpoint_loads():
    _, meta = load_checkpoint(DEFAULT_CHECKPOINT)
    assert meta["updates_done"] > 0
