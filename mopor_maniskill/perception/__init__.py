"""Perception: rendered RGB-D + segmentation arrays -> world-model entries (no simulator imports).

- :mod:`.frames`: camera frames and depth back-projection into world points
- :mod:`.detect`: per-frame detections in ``gt`` or ``rgbd`` mode, optional detector noise
- :mod:`.fusion`: pooling views into ``O`` (objects) and ``R`` (receptacles)
- :mod:`.current`: ``O^V``, ``O^~V`` and the free-surface grid ``M^R`` of the current state
- :mod:`.evaluate`: rgbd against gt (centroid error, box IoU, missed)
"""

from .current import CurrentState, current_state, surfaces_of
from .detect import Detection, PerceptionConfig, PerceptionError, SegmentLabel, detect
from .evaluate import PerceptionErrors, aabb_iou, compare_entries
from .frames import CameraFrame, FrameError, backproject, pixel_rays
from .fusion import SceneMemory, box_from_points, clean_points

__all__ = [
    "CameraFrame", "CurrentState", "Detection", "FrameError", "PerceptionConfig", "PerceptionError",
    "PerceptionErrors", "SceneMemory", "SegmentLabel", "aabb_iou", "backproject", "box_from_points",
    "clean_points", "compare_entries", "current_state", "detect", "pixel_rays", "surfaces_of",
]
