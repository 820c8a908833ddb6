"""Camera frames as plain arrays and depth back-projection into world points.

A :class:`CameraFrame` holds what one head-camera render gives (OpenCV conventions, as
ManiSkill reports them): ``intrinsic`` K (3x3), ``extrinsic`` [R|t] (3x4, world -> camera; the
camera looks along +z, x right, y down), depth in metres (0 = no return) and per-pixel
segmentation ids. Nothing here imports the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["CameraFrame", "FrameError", "TensorLike", "backproject", "backproject_pixels", "pixel_rays"]


class FrameError(ValueError):
    """Arrays that do not form a camera frame; the message names the array and its shape."""


@runtime_checkable
class TensorLike(Protocol):
    """What this module needs of a torch tensor (the env's observations), so that it need not
    import torch: detached and moved to the CPU it gives a numpy array."""

    def detach(self) -> TensorLike: ...

    def cpu(self) -> TensorLike: ...

    def numpy(self) -> np.ndarray: ...


def _np(x) -> np.ndarray:
    if isinstance(x, TensorLike):
        x = x.detach().cpu().numpy()
    return np.asarray(x)


@dataclass(frozen=True, eq=False)
class CameraFrame:
    """One RGB-D + segmentation view. ``depth_m`` (H, W) float, ``segmentation`` (H, W) int,
    ``rgb`` (H, W, 3) uint8 or None, ``intrinsic`` (3, 3), ``extrinsic`` (3, 4) world->camera."""

    depth_m: np.ndarray
    segmentation: np.ndarray
    intrinsic: np.ndarray
    extrinsic: np.ndarray
    rgb: np.ndarray | None = None

    def __post_init__(self):
        d, s = np.asarray(self.depth_m, float), np.asarray(self.segmentation)
        if d.ndim != 2:
            raise FrameError(f"depth_m must be (H, W), got shape {d.shape}")
        if s.shape != d.shape:
            raise FrameError(f"segmentation shape {s.shape} differs from depth shape {d.shape}")
        K, E = np.asarray(self.intrinsic, float), np.asarray(self.extrinsic, float)
        if K.shape != (3, 3):
            raise FrameError(f"intrinsic must be (3, 3), got {K.shape}")
        if E.shape == (4, 4):
            E = E[:3]
        if E.shape != (3, 4):
            raise FrameError(f"extrinsic must be (3, 4) or (4, 4), got {E.shape}")
        object.__setattr__(self, "depth_m", d)
        object.__setattr__(self, "segmentation", s.astype(np.int64))
        object.__setattr__(self, "intrinsic", K)
        object.__setattr__(self, "extrinsic", E)

    @classmethod
    def from_obs(cls, obs: dict, camera: str = "head_camera") -> CameraFrame:
        """From a ManiSkill observation dict (batch of one; depth int16 millimetres)."""
        try:
            data, param = obs["sensor_data"][camera], obs["sensor_param"][camera]
        except KeyError as exc:
            raise FrameError(f"observation has no sensor data/param for camera {camera!r} ({exc})") from None
        for key in ("depth", "segmentation"):
            if key not in data:
                raise FrameError(f"observation of {camera!r} lacks {key!r}: use obs_mode='rgb+depth+segmentation'")
        depth = _np(data["depth"])[0, ..., 0].astype(float) / 1000.0
        seg = _np(data["segmentation"])[0, ..., 0]
        rgb = _np(data["rgb"])[0] if "rgb" in data else None
        return cls(depth, seg, _np(param["intrinsic_cv"])[0], _np(param["extrinsic_cv"])[0], rgb)

    @property
    def shape(self) -> tuple[int, int]:
        return self.depth_m.shape  # type: ignore[return-value]

    @property
    def camera_position(self) -> np.ndarray:
        R, t = self.extrinsic[:, :3], self.extrinsic[:, 3]
        return -R.T @ t


def pixel_rays(frame: CameraFrame, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Camera-frame directions (N, 3) with z = 1 through the centres of the given pixels."""
    K = frame.intrinsic
    x = (cols + 0.5 - K[0, 2]) / K[0, 0]
    y = (rows + 0.5 - K[1, 2]) / K[1, 1]
    return np.stack([x, y, np.ones_like(x)], axis=-1)


def backproject(frame: CameraFrame, mask: np.ndarray | None = None) -> np.ndarray:
    """World points (N, 3) of the pixels in ``mask`` (all pixels if None) with a depth return."""
    valid = frame.depth_m > 0
    if mask is not None:
        m = np.asarray(mask, bool)
        if m.shape != valid.shape:
            raise FrameError(f"mask shape {m.shape} differs from frame shape {valid.shape}")
        valid &= m
    rows, cols = np.nonzero(valid)
    return backproject_pixels(frame, rows, cols)


def backproject_pixels(frame: CameraFrame, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """World points (N, 3) of the given pixels (integer arrays, each with a depth return), in
    their order: :func:`backproject` of a mask is this for the mask's pixels in row-major order."""
    z = frame.depth_m[rows, cols]
    cam = pixel_rays(frame, rows.astype(float), cols.astype(float)) * z[:, None]
    R, t = frame.extrinsic[:, :3], frame.extrinsic[:, 3]
    return (cam - t) @ R  # R^T (p - t), row-wise
