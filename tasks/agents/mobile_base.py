"""The MoPOR agent: a holonomic mobile base with a head-height RGB-D camera.

Virtual joints ``root_x_axis_joint`` / ``root_y_axis_joint`` (prismatic) and
``root_z_rotation_joint`` (continuous yaw) under a fixed root, as in ManiSkill's mobile robots.
No arm: objects are carried by a scripted "magic" grasp implemented by the env (kinematic
attach to ``hold_link``), the abstraction used by task-planning work.

Control modes:

- ``pd_base_vel`` (default): ego-frame velocities ``(vx, vy, wz)`` in m/s and rad/s.
- ``pd_base_pos``: absolute base targets ``(x, y, yaw)`` in the world frame.
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import sapien
from mani_skill.agents.base_agent import BaseAgent, Keyframe
from mani_skill.agents.controllers import PDBaseVelControllerConfig, PDJointPosControllerConfig
from mani_skill.agents.registration import register_agent
from mani_skill.sensors.camera import CameraConfig

from mopor_maniskill.core.agent_model import CAMERA_FAR_M, CAMERA_FOV_RAD, CAMERA_NEAR_M

CAMERA_UID = "head_camera"
#: The agent's control modes; the first is ManiSkill's default when ``control_mode`` is not given.
CONTROL_MODES = ("pd_base_vel", "pd_base_pos")
MAX_LINEAR_SPEED = 1.0
MAX_ANGULAR_SPEED = 2.0
BASE_RESPONSE = ((0.93597, -0.10771, 0.1171, 0.05465), (0.92437, -0.09784, 0.11922, 0.05425),
                 (0.81789, 0.00033, 0.17839, 0.00339))
"""The base's closed-loop response to ``pd_base_pos`` targets on the CPU sim, per joint (x, y,
yaw): ``q[k+1] = a1 q[k] + a2 q[k-1] + b0 t[k+1] + b1 t[k]`` per control step, ``(a1, a2, b0,
b1)``. Identified by ``benchmarks/base_response.py`` (held-out error per joint below 0.2 mm;
a drive that turns and translates at once couples the joints, which this leaves out: 1-2 cm
off along a path, see tests/sim/test_kinematic_navigation.py). Kinematic navigation moves the
base by it. Re-identify it when the URDF's masses, the drive gains or the control rate change."""


def _urdf_path() -> str:
    return str(resources.files("mopor_maniskill.tasks.assets").joinpath("mopor_base.urdf"))


@register_agent()
class MoPORBase(BaseAgent):
    """Holonomic base + head RGB-D camera (``head_camera``, 90 degree FOV, 1.3 m high, 25 degrees down)."""

    uid = "mopor_base"
    urdf_path = _urdf_path()
    fix_root_link = True
    disable_self_collisions = True
    # ManiSkill reads these two as plain class attributes of a BaseAgent (a list, a dict)
    base_joint_names = ["root_x_axis_joint", "root_y_axis_joint", "root_z_rotation_joint"]  # noqa: RUF012
    keyframes = {"rest": Keyframe(pose=sapien.Pose(), qpos=np.zeros(3))}  # noqa: RUF012
    camera_width = 128
    camera_height = 128
    #: What ``gym.make(..., control_mode=...)`` accepts (the keys of the controller configs).
    control_modes = CONTROL_MODES

    @property
    def _sensor_configs(self):
        return [CameraConfig(
            uid=CAMERA_UID, pose=sapien.Pose(), width=self.camera_width, height=self.camera_height,
            fov=CAMERA_FOV_RAD, near=CAMERA_NEAR_M, far=CAMERA_FAR_M, entity_uid="camera_link")]

    @property
    def _controller_configs(self):
        vel = PDBaseVelControllerConfig(
            self.base_joint_names, lower=[-MAX_LINEAR_SPEED, -MAX_LINEAR_SPEED, -MAX_ANGULAR_SPEED],
            upper=[MAX_LINEAR_SPEED, MAX_LINEAR_SPEED, MAX_ANGULAR_SPEED], damping=1000, force_limit=1000)
        pos = PDJointPosControllerConfig(
            self.base_joint_names, lower=None, upper=None, stiffness=4000, damping=1000,
            force_limit=2000, normalize_action=False)
        return {"pd_base_vel": {"base": vel}, "pd_base_pos": {"base": pos}}

    @property
    def hold_link(self):
        return self.robot.links_map["hold_link"]

    @property
    def base_link(self):
        return self.robot.links_map["base_link"]

    def base_pose2d(self) -> np.ndarray:
        """(x, y, yaw) of the base from the virtual joints, shape (num_envs, 3), float32; on the
        CPU sim read straight from its articulations (the values ``get_qpos`` would give, without
        the tensor round trip: the skills read it every control step)."""
        if not self.scene.gpu_sim_enabled:
            objs = self.robot._objs
            if len(objs) == 1:  # one env: its (fresh) qpos array, without the stack
                return objs[0].qpos[None, :3]
            return np.stack([art.qpos[:3] for art in objs])
        return self.robot.get_qpos()[:, :3].cpu().numpy()
