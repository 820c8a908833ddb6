"""MoPOR-Rearrange-v1: multi-room object rearrangement under partial observability."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import sapien
import torch
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils import sapien_utils
from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.pose import Pose

from mopor_maniskill.core.default_episode import default_episode
from mopor_maniskill.core.episode import EpisodeSpec, EpisodeSpecError, load_episode

from ..agents.mobile_base import BASE_RESPONSE, MoPORBase
from ..scene.apartment import ApartmentSceneBuilder, SegmentInfo, yaw_quat
from .env_kwargs import EnvKwargError, check_env_kwargs
from .render_backend import default_render_backend, keep_renderer_warm

_BASE_RESPONSE = np.asarray(BASE_RESPONSE, dtype=np.float64)
_BASE_RESPONSE[:, 3] += 1.0 - _BASE_RESPONSE.sum(1)  # unit gain: a base held at its target stays there

SUCCESS_THRESHOLD_M = 0.10
PHASES = ("goal", "current")

__all__ = ["SUCCESS_THRESHOLD_M", "MoPORRearrangeEnv"]


@register_env("MoPOR-Rearrange-v1", max_episode_steps=100_000)
class MoPORRearrangeEnv(BaseEnv):
    """**Task Description:**
    Restore a multi-room apartment to its tidy goal state. The agent (a holonomic mobile base
    with a head-height RGB-D camera and a scripted magic grasp) first sees the tidy *goal*
    state (``reset(options={"phase": "goal"})``), then the shuffled *current* state (the default
    phase). Some misplaced objects are out of view (P.O.) and some sit inside closed articulated
    receptacles (F.O.: fridges, cabinets, wardrobes with revolute doors; dressers, nightstands,
    TV stands with prismatic drawers). Swapped objects and blocked goals occur.

    **Randomizations:**
    - the episode comes from ``episode=`` (an EpisodeSpec dict or JSON path); else from
      ``layout_seed=``; else the reset seed picks a default episode
      (:func:`mopor_maniskill.core.default_episode.default_episode`): room sizes and types,
      doorways, furniture, object categories, sizes and placements, the agent's start pose
    - nothing else is random: the same episode always gives the same scene and first frame

    **Success Conditions:**
    - every object's centre is within 0.10 m of its goal position (receptacle-relative for
      objects on a drawer, which moves with its joint); objects that start at their goal must
      stay there

    **Segmentation:** ``env.unwrapped.segment_table`` maps each segmentation id to a
    :class:`SegmentInfo` (kind object / receptacle / wall / floor / agent, id, category, room).

    **Observations:** every mode in ``SUPPORTED_OBS_MODES`` and any ``+``-combination of camera
    textures (``any_textures``). The state modes add ``extra/object_positions``, the objects'
    centres in episode order: ``(1, n, 3)`` in ``state_dict``, flattened to ``(1, 3n)`` inside
    the flat ``state`` vector (ManiSkill's default mode).

    **Kwargs** (checked before the simulator starts; a bad one raises
    :class:`~mopor_maniskill.tasks.envs.env_kwargs.EnvKwargError`, a ``ValueError`` naming it):
    ``episode``, ``layout_seed`` (int >= 0), ``n_rooms`` (int >= 1), ``n_objects`` (1 to 79,
    and no more than fit the default apartment), ``asset_tier`` (``primitive`` | ``real``),
    ``camera_width`` / ``camera_height`` (int >= 1), ``robot_uids`` (``mopor_base``) and
    ManiSkill's ``obs_mode``, ``control_mode`` (``pd_base_vel`` | ``pd_base_pos``),
    ``num_envs`` (1), ``render_mode``, ``reward_mode``, ``reconfiguration_freq`` (int >= 0) and
    the camera overrides ``sensor_configs`` / ``human_render_camera_configs`` /
    ``viewer_camera_configs`` (width, height int >= 1; fov in (0, pi); 0 < near < far). ``render_backend`` defaults to the GPU where SAPIEN finds CUDA, else the
    CPU (:mod:`~mopor_maniskill.tasks.envs.render_backend`).
    """

    SUPPORTED_ROBOTS = ["mopor_base"]  # noqa: RUF012  (a list, as ManiSkill's BaseEnv declares it)
    SUPPORTED_OBS_MODES = ("state", "state_dict", "none", "sensor_data", "any_textures", "pointcloud",
                           "rgb", "depth", "segmentation", "rgbd", "rgb+depth", "rgb+depth+segmentation",
                           "rgb+segmentation", "depth+segmentation")
    agent: MoPORBase

    def __init__(self, *args, episode: str | dict | None = None, layout_seed: int | None = None,
                 n_rooms: int = 4, n_objects: int = 12, asset_tier: str = "primitive",
                 camera_width: int = 128, camera_height: int = 128, robot_uids: str = "mopor_base",
                 **kwargs):
        checked = check_env_kwargs(
            layout_seed=layout_seed, n_rooms=n_rooms, n_objects=n_objects, asset_tier=asset_tier,
            camera_width=camera_width, camera_height=camera_height, robot_uids=robot_uids,
            supported_obs_modes=self.SUPPORTED_OBS_MODES, base_kwargs=kwargs,
            supported_reward_modes=self.SUPPORTED_REWARD_MODES)
        self.asset_tier = asset_tier
        self._n_rooms = checked.n_rooms
        self._n_objects = checked.n_objects
        if episode is not None:
            self._episode_mode = "fixed"
            self._spec = self._coerce_episode(episode)
        elif checked.layout_seed is not None:
            self._episode_mode = "fixed"
            self._spec = self._default_episode(checked.layout_seed)
        else:
            self._episode_mode = "seed"
            self._spec = self._default_episode(0)
        self._phase = "current"
        self._held: str | None = None
        self.scene_builder: ApartmentSceneBuilder | None = None
        self.segment_table: dict[int, SegmentInfo] = {}
        #: When False, ``step()`` does not render the cameras: its observation carries the
        #: ``sensor_param`` and ``sensor_data`` of the last rendered frame (agent state and extras
        #: stay current), while ``reset()`` and ``get_obs()`` always render. A camera frame costs
        #: ~5 ms on lavapipe against ~1 ms of physics, so the skills switch it off and render only
        #: the frames perception processes (:class:`~mopor_maniskill.skills.primitives.SkillContext`).
        self.render_sensors_on_step = True
        self._in_step = False
        self._last_sensor_obs: dict | None = None
        sensor_configs = dict(kwargs.pop("sensor_configs", {}) or {})
        sensor_configs.setdefault("width", checked.camera_width)
        sensor_configs.setdefault("height", checked.camera_height)
        kwargs.setdefault("sim_backend", "physx_cpu")
        if "render_backend" not in kwargs:
            kwargs["render_backend"] = default_render_backend()
        super().__init__(*args, robot_uids=robot_uids, sensor_configs=sensor_configs, **kwargs)
        keep_renderer_warm(self._render_device)

    # ------------------------------------------------------------------ episode handling
    def _default_episode(self, seed: int) -> EpisodeSpec:
        try:
            return default_episode(seed, n_rooms=self._n_rooms, n_objects=self._n_objects)
        except ValueError as e:  # too many objects for the apartment's free surfaces
            raise EnvKwargError(
                "n_objects", self._n_objects, f"at most what fits the {self._n_rooms}-room default apartment "
                "(fewer objects or more rooms)", detail=f"default episode of seed {seed}: {e}") from e

    @staticmethod
    def _coerce_episode(episode) -> EpisodeSpec:
        if isinstance(episode, EpisodeSpec):
            return episode
        if isinstance(episode, dict):
            return EpisodeSpec.from_dict(episode, "<episode dict>")
        if isinstance(episode, (str, Path)):
            return load_episode(episode)
        raise EpisodeSpecError("<episode>", "", "an EpisodeSpec, a dict or a JSON path", episode)

    @property
    def episode_spec(self) -> EpisodeSpec:
        """The EpisodeSpec the scene was built from."""
        return self._spec

    @property
    def phase(self) -> str:
        return self._phase

    def reset(self, seed=None, options=None):
        options = dict(options or {})
        phase = options.pop("phase", "current")
        if phase not in PHASES:
            raise ValueError(f"options['phase'] must be one of {PHASES}, got {phase!r}")
        new_spec = None
        if "episode" in options:
            new_spec = self._coerce_episode(options.pop("episode"))
            self._episode_mode = "fixed"
        elif self._episode_mode == "seed" and seed is not None and getattr(self, "_reconfig_counter", None) is not None:
            s = int(seed[0] if isinstance(seed, (list, tuple, np.ndarray)) else seed)
            if s != self._spec.seed:
                new_spec = self._default_episode(s)
        if new_spec is not None and new_spec != self._spec:
            self._spec = new_spec
            options["reconfigure"] = True
        self._phase = phase
        return super().reset(seed=seed, options=options)

    def step(self, action):
        self._in_step = True
        try:
            return super().step(action)
        finally:
            self._in_step = False

    def step_base(self, target) -> bool:
        """One control step toward the absolute base target ``(x, y, yaw)``, for the scripted skills.

        On the CPU sim in ``pd_base_pos`` with ``render_sensors_on_step`` off this runs exactly
        the physics of ``step(target)`` (the same drive targets, substeps and hooks) but skips
        what the skills never read: the observation, ``evaluate()`` and the reward, which cost
        more than the physics itself (docs/timing.md). Returns False, having done nothing, where
        that path does not apply (GPU sim, another control mode, rendering every step); the
        caller then calls :meth:`step`.
        """
        if self.render_sensors_on_step:
            return False
        action = np.asarray(target, dtype=np.float32).reshape(-1)
        if np.isnan(action).any():
            raise ValueError(f"base target must not be NaN, got {action}")
        if not self._drive_base_to(action):
            return False
        self._before_control_step()
        for _ in range(self._sim_steps_per_control):
            self.agent.before_simulation_step()
            self._before_simulation_step()
            self.scene.step()
            self._after_simulation_step()
        self._after_control_step()
        self._elapsed_steps += 1
        return True

    def _drive_base_to(self, action: np.ndarray) -> bool:
        """Set the base drive's target to ``action`` (float32 ``(x, y, yaw)``) as its controller's
        ``set_action`` would; False, having done nothing, where the skills' lean steps do not
        apply (GPU sim, another control mode, a delta or interpolating controller)."""
        if self.gpu_sim_enabled or self.control_mode != "pd_base_pos":
            return False
        base = self.agent.controller.controllers["base"]
        if base.config.use_delta or base.config.interpolate:
            return False
        base._step = 0
        base._target_qpos = torch.from_numpy(action[None].copy())
        for joint, value in zip(base.joints, action, strict=True):
            joint._objs[0].drive_target = np.array([value], dtype=np.float32)
        return True

    _base_last = None  # (base pose before the last control step, that step's target)

    def step_base_kinematic(self, target) -> bool:
        """One control step toward the base target ``(x, y, yaw)`` without physics, for kinematic
        navigation (docs/design.md, "Simulation cost"): the base moves as its ``pd_base_pos``
        drive would take it in free space (:data:`~mopor_maniskill.tasks.agents.mobile_base.BASE_RESPONSE`,
        from the pose before and after the last control step and the last target), the drive then
        targets ``target`` and a held object follows. Nothing resolves contacts: the caller checks
        that the way is clear. Returns False, having done nothing, where this does not apply (GPU
        sim, a control mode other than ``pd_base_pos``)."""
        t1 = np.asarray(target, dtype=np.float64).reshape(-1)
        if t1.shape != (3,) or not np.isfinite(t1).all():
            raise ValueError(f"base target must be three finite numbers (x, y, yaw), got {target!r}")
        if not self._drive_base_to(t1.astype(np.float32)):
            return False
        art = self.agent.robot._objs[0]
        q1 = np.asarray(art.qpos[:3], dtype=np.float64)
        if self._base_last is None:  # no control step since the reset: at rest, on target
            q0, t0 = q1, q1
        else:
            q0, t0 = self._base_last
        c = _BASE_RESPONSE
        q2 = c[:, 0] * q1 + c[:, 1] * q0 + c[:, 2] * t1 + c[:, 3] * t0
        self._base_last = (q1, t1)
        dt = 1.0 / self.control_freq
        art.qpos = q2.astype(np.float32)
        art.qvel = ((q2 - q1) / dt).astype(np.float32)
        self._follow_held()
        self._elapsed_steps += 1
        return True

    def render_view(self) -> dict:
        """The camera part of ``get_obs()`` rendered now: ``sensor_param`` and ``sensor_data``, the
        same arrays, without the ``agent`` and ``extra`` parts and the ``evaluate()`` behind them,
        which the skills' perception never reads (docs/design.md, "Simulation cost"). Where the
        observation mode is not an image mode with texture transforms (state, point cloud, raw
        sensor data, a flattened state part) this is ``get_obs()`` itself."""
        if self._obs_mode in ("none", "state", "state_dict", "pointcloud", "sensor_data") or self.obs_mode_struct.state:
            return self.get_obs()
        obs = {"sensor_param": self.get_sensor_params(), "sensor_data": self._get_obs_sensor_data(True)}
        self._last_sensor_obs = dict(obs)
        return obs

    # ------------------------------------------------------------------ ManiSkill hooks
    def _get_obs_with_sensor_data(self, info: dict, apply_texture_transforms: bool = True) -> dict:
        if self._in_step and not self.render_sensors_on_step and self._last_sensor_obs is not None:
            return dict(agent=self._get_obs_agent(), extra=self._get_obs_extra(info), **self._last_sensor_obs)
        obs = super()._get_obs_with_sensor_data(info, apply_texture_transforms)
        self._last_sensor_obs = {"sensor_param": obs["sensor_param"], "sensor_data": obs["sensor_data"]}
        return obs

    def _load_agent(self, options: dict):
        # the base sits at the world origin; its virtual joints carry it to the start pose
        super()._load_agent(options, sapien.Pose(p=[0, 0, 0]))

    def _load_scene(self, options: dict):
        self.scene_builder = ApartmentSceneBuilder(self, self._spec, self.asset_tier)
        self.scene_builder.build()
        self._held = None
        self._last_sensor_obs = None

    def _after_reconfigure(self, options):
        super()._after_reconfigure(options)
        table = self.scene_builder.segment_table()
        for link in self.agent.robot.links:
            table[int(link._objs[0].entity.per_scene_id)] = SegmentInfo("agent", "agent", link.name, "")
        self.segment_table = table

    def _load_lighting(self, options: dict):
        self.scene.set_ambient_light([0.45, 0.45, 0.45])
        self.scene.add_directional_light([0.3, 0.2, -1.0], [0.7, 0.7, 0.7], shadow=False)
        self.scene.add_directional_light([-0.3, -0.4, -1.0], [0.25, 0.25, 0.25], shadow=False)

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        self._held = None
        self._base_last = None
        self.scene_builder.initialize(self._phase)
        s = self._spec.agent_start
        self.agent.robot.set_qpos(torch.tensor([[s.x, s.y, s.yaw]], dtype=torch.float32))
        self.agent.robot.set_qvel(torch.zeros((1, 3)))
        self.agent.controller.reset()

    @property
    def _default_sensor_configs(self):
        return []

    @property
    def _default_human_render_camera_configs(self):
        x0, y0, x1, y1 = self._spec.layout.bounds
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        fov = 1.0
        span = max(x1 - x0, (y1 - y0)) / 2 + 0.5
        height = span / math.tan(fov / 2) + 0.5
        pose = sapien_utils.look_at(eye=[cx, cy - 0.01, height], target=[cx, cy, 0.0])
        return CameraConfig("top_down", pose, 512, 512, fov, 0.1, height + 5.0)

    def _before_control_step(self):
        if not self.gpu_sim_enabled and self.control_mode == "pd_base_pos":
            # what a kinematic step continues from: the pose before this step and its target
            base = self.agent.controller.controllers["base"]
            self._base_last = (np.asarray(self.agent.robot._objs[0].qpos[:3], dtype=np.float64),
                               np.asarray([float(j._objs[0].drive_target[0]) for j in base.joints]))
        self._follow_held()

    def _after_simulation_step(self):
        self._follow_held()

    # ------------------------------------------------------------------ magic grasp
    @property
    def held_object(self) -> str | None:
        """Id of the object the agent carries, or None."""
        return self._held

    def attach(self, object_id: str) -> None:
        """Scripted grasp: the object becomes kinematic and follows the agent's ``hold_link``."""
        if self._held is not None:
            raise RuntimeError(f"already holding {self._held!r}")
        actor = self.scene_builder.objects[object_id]
        for body in actor._bodies:
            body.kinematic = True
        self._held = object_id
        self._follow_held()

    def detach(self, position: tuple[float, float, float], yaw: float = 0.0) -> None:
        """Release the held object at ``position`` (world, box centre) and hand it back to physics."""
        if self._held is None:
            raise RuntimeError("not holding anything")
        actor = self.scene_builder.objects[self._held]
        actor.set_pose(Pose.create_from_pq(torch.tensor([position], dtype=torch.float32),
                                           torch.tensor([yaw_quat(yaw)], dtype=torch.float32)))
        for body in actor._bodies:
            body.kinematic = False
            body.wake_up()
        actor.set_linear_velocity(torch.zeros((1, 3)))
        actor.set_angular_velocity(torch.zeros((1, 3)))
        self._held = None

    def _follow_held(self):
        if self._held is None:
            return
        actor = self.scene_builder.objects[self._held]
        if self.gpu_sim_enabled:
            actor.set_pose(self.agent.hold_link.pose)
            return
        # CPU sim: the same float32 pose copied entity to entity (six times per control step)
        link_pose = self.agent.hold_link._objs[0].entity_pose
        actor._objs[0].pose = sapien.Pose(link_pose.p, link_pose.q)

    # ------------------------------------------------------------------ articulation helpers
    def set_receptacle_open(self, receptacle_id: str, fraction: float, joint: str | None = None) -> None:
        """Drive a receptacle's joints (or one ``joint``) toward ``fraction`` of their open limit."""
        rec = self._spec.receptacle(receptacle_id)
        if not rec.articulated:
            raise ValueError(f"receptacle {receptacle_id} is not articulated")
        art = self.scene_builder.receptacles[receptacle_id]
        for j in rec.joints:
            if joint is None or j.name == joint:
                art.joints_map[j.name].set_drive_target(j.lower + fraction * (j.upper - j.lower))

    def agent_contacts(self) -> tuple[str, ...]:
        """What touches the agent now, from the physics contacts (CPU sim): receptacle and object
        ids, and ``wall:K`` for walls; the floor is left out. Sorted, each once; empty on the GPU
        sim. Used to name what a base that no longer moves is caught on."""
        if self.gpu_sim_enabled:
            return ()
        agent = self.agent.robot.name
        found = set()
        for c in self.scene.px.get_contacts():
            names = []
            for b in c.bodies:
                art = getattr(b, "articulation", None)
                names.append(art.name if art is not None else b.entity.name)
            if not any(n.endswith(agent) for n in names):
                continue
            for n in names:
                tag = n.split("_", 1)[1] if n.startswith("scene-") else n  # "scene-0_rec:..." -> "rec:..."
                if n.endswith(agent) or tag.startswith("floor:"):
                    continue
                found.add(tag.split(":", 1)[1] if tag.startswith(("rec:", "obj:")) else tag)
        return tuple(sorted(found))

    def receptacle_qpos(self, receptacle_id: str) -> np.ndarray:
        art = self.scene_builder.receptacles[receptacle_id]
        if not self.gpu_sim_enabled:  # the array get_qpos() wraps on the CPU sim, without the tensor
            return art._objs[0].qpos
        return art.get_qpos()[0].cpu().numpy()

    # ------------------------------------------------------------------ evaluation
    def object_positions(self) -> dict[str, np.ndarray]:
        """World positions of every object's box centre."""
        objs = self.scene_builder.objects
        if not self.gpu_sim_enabled:  # fast path: read the SAPIEN entity poses directly
            return {oid: np.asarray(a._objs[0].pose.p, dtype=np.float64) for oid, a in objs.items()}
        return {oid: a.pose.p[0].cpu().numpy() for oid, a in objs.items()}

    def _goal_table(self):
        """Per object: (link key or None, local goal point); cached per scene build."""
        if getattr(self, "_goal_cache_for", None) is self.scene_builder:
            return self._goal_cache
        static, moving = {}, {}
        for o in self._spec.objects:
            rec = self._spec.receptacle(o.goal.receptacle_id)
            surf = rec.surface(o.goal.surface_id)
            if rec.articulated and surf.link != "body":
                c, si = math.cos(rec.pose.yaw), math.sin(rec.pose.yaw)
                rec_T = np.array([[c, -si, 0, rec.pose.x], [si, c, 0, rec.pose.y], [0, 0, 1, 0], [0, 0, 0, 1]])
                local = np.linalg.inv(rec_T) @ np.array([*o.goal.position, 1.0])
                moving[o.id] = ((rec.id, surf.link), local)
            else:
                static[o.id] = np.array(o.goal.position, dtype=np.float64)
        self._goal_cache = (static, moving)
        self._goal_cache_for = self.scene_builder
        return self._goal_cache

    def goal_positions_now(self) -> dict[str, np.ndarray]:
        """Goal positions in the world given the receptacles' current joint positions.

        Goals on a drawer move with the drawer (receptacle-relative success)."""
        static, moving = self._goal_table()
        out = dict(static)
        link_T = {}
        for oid, (key, local) in moving.items():
            if key not in link_T:
                link_T[key] = self.scene_builder.receptacles[key[0]].links_map[key[1]].pose \
                    .to_transformation_matrix()[0].cpu().numpy()
            out[oid] = (link_T[key] @ local)[:3]
        return out

    def misplaced_objects(self) -> dict[str, float]:
        """Each object not within ``SUCCESS_THRESHOLD_M`` of its goal now (a held one counts), with
        its distance from the goal in metres: what ``evaluate()`` counts as misplaced."""
        pos = self.object_positions()
        goal = self.goal_positions_now()
        out = {}
        for oid in pos:
            d = float(np.linalg.norm(pos[oid] - goal[oid]))
            if oid == self._held or not d <= SUCCESS_THRESHOLD_M:
                out[oid] = d
        return out

    def evaluate(self):
        n = len(self.scene_builder.objects)
        at_goal = n - len(self.misplaced_objects())
        return {
            "success": torch.tensor([at_goal == n], dtype=torch.bool),
            "num_objects_at_goal": torch.tensor([at_goal], dtype=torch.int32),
            "num_misplaced": torch.tensor([n - at_goal], dtype=torch.int32),
        }

    def _get_obs_extra(self, info: dict):
        q = self.agent.robot.get_qpos()[:, :3]
        obs = {"base_pose": q, "holding": torch.tensor([[self._held is not None]], dtype=torch.bool)}
        if self.obs_mode_struct.use_state:
            objs = list(self.scene_builder.objects.values())
            pos = torch.stack([a.pose.p[0] for a in objs])[None] if objs else torch.zeros((1, 0, 3))
            # the flat "state" modes hstack every extra: (1, n, 3) -> (1, 3n), objects in spec order
            obs["object_positions"] = pos.reshape(1, -1) if self.obs_mode_struct.state else pos
        return obs

    def compute_dense_reward(self, obs: Any, action: torch.Tensor, info: dict):
        return -info["num_misplaced"].float()

    def compute_normalized_dense_reward(self, obs: Any, action: torch.Tensor, info: dict):
        return 1.0 - info["num_misplaced"].float() / max(1, len(self._spec.objects))
