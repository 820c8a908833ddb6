"""Egocentric and top-down mp4s of an evaluation episode (``mopor eval --video``)."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

__all__ = ["FrameRecorder"]


class FrameRecorder(gym.Wrapper):
    """Keeps every ``every``-th egocentric RGB frame and every ``topdown_every``-th rendered
    top-down frame (default: ``every``; 0: none) while ``active``.

    The env must be made with ``render_mode="rgb_array"`` for the top-down frames (the env's
    human render camera looks down on the apartment). A top-down frame costs a render of its
    own: a sparser ``topdown_every`` makes a cheap time-lapse.
    """

    def __init__(self, env, every: int = 3, max_frames: int = 3000, topdown_every: int | None = None):
        super().__init__(env)
        self.every = int(every)
        self.topdown_every = self.every if topdown_every is None else int(topdown_every)
        self.max_frames = int(max_frames)
        self.active = False
        self.ego: list[np.ndarray] = []
        self.top: list[np.ndarray] = []
        self._k = 0

    def step(self, action):
        out = self.env.step(action)
        self._k += 1
        if not self.active:
            return out
        if self._k % self.every == 0 and len(self.ego) < self.max_frames:
            u = self.env.unwrapped
            obs = out[0] if getattr(u, "render_sensors_on_step", True) else u.get_obs()
            self.ego.append(np.asarray(obs["sensor_data"]["head_camera"]["rgb"][0].cpu().numpy()))
        if (self.topdown_every > 0 and self._k % self.topdown_every == 0 and len(self.top) < self.max_frames
                and self.env.unwrapped.render_mode == "rgb_array"):
            self.top.append(np.asarray(self.env.render()[0].cpu().numpy()))
        return out

    def write(self, folder: str | Path, stem: str, fps: int = 20) -> list[Path]:
        """Write ``<stem>_ego.mp4`` and ``<stem>_topdown.mp4``; returns the paths written."""
        import imageio.v2 as imageio

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        written = []
        for name, frames in (("ego", self.ego), ("topdown", self.top)):
            if frames:
                p = folder / f"{stem}_{name}.mp4"
                imageio.mimwrite(p, frames, fps=fps, macro_block_size=1)
                written.append(p)
        return written
