"""``mopor demo``: render the default apartment and drive the agent through every room.

Writes to ``--out`` (default ``outputs/demo``): a labelled top-down map, the rendered top-down
view, the first egocentric RGB / depth / segmentation images, an egocentric mp4 and a
top-down mp4 (ManiSkill's RecordEpisode wrapper) of the agent touring the rooms.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro


@dataclass(frozen=True)
class DemoArgs:
    """Render the default MoPOR apartment and tour it."""

    out: Path = Path("outputs/demo")
    """Output folder."""
    seed: int = 0
    """Seed of the default episode (layout, furniture, objects)."""
    n_rooms: int = 4
    """Rooms in the apartment."""
    n_objects: int = 12
    """Objects in the episode."""
    camera: int = 256
    """Egocentric camera width and height in pixels."""
    asset_tier: str = "primitive"
    """'primitive' (procedural geometry) or 'real' (Sweet Home 3D + YCB meshes)."""
    video: bool = True
    """Write the mp4s (the pictures are always written)."""
    max_rooms_toured: int = 0
    """Stop the tour after this many rooms (0 = all)."""


def tour_waypoints(spec, geodesics) -> list[np.ndarray]:
    """Collision-free paths visiting a free point near every room's centre, start room first."""
    from mopor_maniskill.core.default_episode import find_start_pose

    rng = np.random.default_rng(spec.seed)
    here = np.array([spec.agent_start.x, spec.agent_start.y])
    start_room = spec.layout.room_at(*here)
    rooms = sorted(spec.layout.rooms, key=lambda r: (r is not start_room, np.hypot(*(np.array(r.center) - here))))
    paths = []
    for room in rooms:
        goal = np.array(room.center)
        res = geodesics.path(here, goal)
        if not res.reachable:  # the centre is inside furniture: pick a free spot in the room
            p = find_start_pose([room], spec.receptacles, rng)
            res = geodesics.path(here, np.array([p.x, p.y]))
        if res.reachable:
            paths.append(np.asarray(res.waypoints))
            here = np.asarray(res.waypoints[-1])
    return paths


def run_demo(args: DemoArgs) -> dict:
    import gymnasium as gym
    import imageio.v2 as imageio

    import mopor_maniskill  # noqa: F401
    from mopor_maniskill.core.default_episode import default_episode
    from mopor_maniskill.core.navgrid import M2D, Geodesics
    from mopor_maniskill.skills.motion import drive_along, turn_to
    from mopor_maniskill.viz import save_topdown

    t0 = time.time()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    spec = default_episode(args.seed, n_rooms=args.n_rooms, n_objects=args.n_objects)
    (out / "episode.json").write_text(spec.to_json())
    written = {"episode": str(out / "episode.json")}
    written["topdown_map"] = save_topdown(spec, out / "topdown_map.png", phase="both")

    env = gym.make("MoPOR-Rearrange-v1", episode=spec.to_dict(), obs_mode="rgb+depth+segmentation",
                   render_mode="rgb_array", control_mode="pd_base_pos", camera_width=args.camera,
                   camera_height=args.camera, asset_tier=args.asset_tier,
                   human_render_camera_configs=dict(width=320, height=320))
    if args.video:
        from mani_skill.utils.wrappers import RecordEpisode
        env = RecordEpisode(env, output_dir=str(out), save_trajectory=False, save_video=True,
                            video_fps=20, max_steps_per_video=100_000)
    obs, _ = env.reset(seed=args.seed)
    cam = obs["sensor_data"]["head_camera"]
    imageio.imwrite(out / "ego_rgb.png", cam["rgb"][0].cpu().numpy())
    depth_m = cam["depth"][0, ..., 0].cpu().numpy().astype(np.float32) / 1000.0
    imageio.imwrite(out / "ego_depth.png", _colorize(depth_m))
    seg = cam["segmentation"][0, ..., 0].cpu().numpy()
    imageio.imwrite(out / "ego_segmentation.png", _seg_colors(seg))
    imageio.imwrite(out / "topdown_render.png", np.asarray(env.render()[0].cpu().numpy()))
    written.update(ego_rgb=str(out / "ego_rgb.png"), ego_depth=str(out / "ego_depth.png"),
                   ego_segmentation=str(out / "ego_segmentation.png"),
                   topdown_render=str(out / "topdown_render.png"))

    geo = Geodesics(M2D.from_episode(spec))
    paths = tour_waypoints(spec, geo)
    if args.max_rooms_toured:
        paths = paths[: args.max_rooms_toured]
    frames = []

    def grab(o):
        if len(frames) < 4000:
            frames.append(o["sensor_data"]["head_camera"]["rgb"][0].cpu().numpy())

    travelled = 0.0
    steps = 0
    for path in paths:
        res = drive_along(env, path[1:], on_step=grab)
        travelled += res.traversal_m
        steps += res.steps
        r = turn_to(env, res.final_pose[2] + np.pi, on_step=grab)  # look around the room
        steps += r.steps
    planned = float(sum(np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in paths))
    save_topdown(spec, out / "tour_path.png", phase="current", paths=paths, title="tour path")
    written["tour_path"] = str(out / "tour_path.png")
    env.close()
    if args.video and frames:
        imageio.mimwrite(out / "ego_tour.mp4", frames, fps=20, macro_block_size=1)
        written["ego_video"] = str(out / "ego_tour.mp4")
        mp4s = sorted(p for p in out.glob("*.mp4") if p.name != "ego_tour.mp4")
        if mp4s:
            top = out / "topdown_tour.mp4"
            mp4s[-1].replace(top)
            written["topdown_video"] = str(top)
    summary = dict(episode_id=spec.episode_id, rooms=len(spec.layout.rooms), receptacles=len(spec.receptacles),
                   articulated=sum(r.articulated for r in spec.receptacles), objects=len(spec.objects),
                   rooms_toured=len(paths), planned_path_m=round(planned, 3), travelled_m=round(travelled, 3),
                   control_steps=steps, wall_s=round(time.time() - t0, 1), files=written)
    (out / "demo.json").write_text(json.dumps(summary, indent=1))
    return summary


def _colorize(depth_m: np.ndarray) -> np.ndarray:
    import matplotlib

    d = np.clip(depth_m / max(1e-6, float(np.percentile(depth_m[depth_m > 0], 99)) if (depth_m > 0).any() else 1.0), 0, 1)
    return (matplotlib.colormaps["viridis"](d)[..., :3] * 255).astype(np.uint8)


def _seg_colors(seg: np.ndarray) -> np.ndarray:
    rng = np.random.default_rng(0)
    lut = rng.integers(40, 255, size=(int(seg.max()) + 1, 3), dtype=np.uint8)
    lut[0] = 0
    return lut[seg]


def main(argv: list[str]) -> int:
    args = tyro.cli(DemoArgs, args=argv, prog="mopor demo")
    s = run_demo(args)
    print(f"demo: {s['rooms']} rooms, {s['receptacles']} receptacles ({s['articulated']} articulated), "
          f"{s['objects']} objects; toured {s['rooms_toured']} rooms, {s['travelled_m']:.1f} m "
          f"(planned {s['planned_path_m']:.1f} m) in {s['wall_s']:.0f} s")
    for k, v in s["files"].items():
        print(f"  {k:18s} {v}")
    return 0
