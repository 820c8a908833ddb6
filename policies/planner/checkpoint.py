"""Saving and loading DSG-CQL checkpoints, with a format/version check and clear errors."""

from __future__ import annotations

import pickle
import warnings
from pathlib import Path

import torch

from mopor_maniskill.core.output_paths import atomic_write_with

from .dsg import EDGE_FEATURES, NODE_LAYOUTS
from .gnn import DSGQNet, QNetConfig

CHECKPOINT_FORMAT = "mopor-dsg-cql"
CHECKPOINT_VERSION = 1
DEFAULT_CHECKPOINT = Path(__file__).resolve().parents[1] / "weights" / "dsg_cql.pt"


class CheckpointError(ValueError):
    """A checkpoint that this code cannot load; the message names the file and the mismatch."""


def save_checkpoint(net: DSGQNet, path: str | Path, meta: dict | None = None) -> Path:
    """Write the checkpoint atomically: an interrupted save leaves the old file (or none)."""
    blob = {
        "format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION,
        "node_features": list(net.node_features), "edge_features": list(EDGE_FEATURES),
        "config": net.config_dict(), "state_dict": net.state_dict(), "meta": meta or {},
    }
    return atomic_write_with(path, lambda tmp: torch.save(blob, tmp))


def load_checkpoint(path: str | Path | None = None) -> tuple[DSGQNet, dict]:
    """Load a Q-network; raises :class:`CheckpointError` for a wrong format, version, feature
    layout or parameter shape."""
    p = Path(path) if path is not None else DEFAULT_CHECKPOINT
    if not p.is_file():
        raise CheckpointError(f"{p}: no such checkpoint file (train one with 'mopor planner train')")
    try:
        with warnings.catch_warnings():  # torch's unpickler warns about any foreign pickle first
            warnings.filterwarnings("ignore", category=UserWarning, module=r"torch\._weights_only_unpickler")
            ck = torch.load(p, map_location="cpu", weights_only=True)
    # torch raises many unrelated types for a file that is not one of its archives (a text file:
    # KeyError); its own message would suggest weights_only=False, which is never the fix here
    except (RuntimeError, EOFError, OSError, ValueError, KeyError, IndexError, TypeError, AttributeError,
            pickle.UnpicklingError) as exc:
        raise CheckpointError(f"{p}: not a DSG-CQL checkpoint (not a torch archive of tensors, or a damaged "
                              f"one: {type(exc).__name__})") from None
    if not isinstance(ck, dict) or ck.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{p}: format is {ck.get('format') if isinstance(ck, dict) else type(ck)!r}, expected {CHECKPOINT_FORMAT!r}")
    if ck.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(f"{p}: checkpoint version {ck.get('version')!r}, this code reads version {CHECKPOINT_VERSION}")
    node_features = tuple(ck.get("node_features", ()))
    if node_features not in NODE_LAYOUTS:
        raise CheckpointError(f"{p}: node_features {ck.get('node_features')!r} are none of this code's layouts "
                              f"{[list(f) for f in NODE_LAYOUTS]!r}")
    if tuple(ck.get("edge_features", ())) != tuple(EDGE_FEATURES):
        raise CheckpointError(f"{p}: edge_features {ck.get('edge_features')!r} differ from this code's "
                              f"{list(EDGE_FEATURES)!r}")
    try:
        cfg = QNetConfig(**ck["config"])
    except TypeError as exc:
        raise CheckpointError(f"{p}: bad network config {ck.get('config')!r} ({exc})") from None
    net = DSGQNet(cfg, node_features)
    try:
        net.load_state_dict(ck["state_dict"], strict=True)
    except RuntimeError as exc:
        raise CheckpointError(f"{p}: parameter names/shapes do not match network config {ck['config']!r}: {exc}") from None
    net.eval()
    return net, dict(ck.get("meta", {}))
