"""Low-level base motion through the env's ``pd_base_pos`` controller.

The base target advances toward each waypoint by at most ``speed_m_s * dt`` per control step
(and the heading turns toward the direction of travel). Physically (the default) the base really
moves under physics and collides with what is in its way. Kinematically (``clear`` given to
:func:`drive_along`, ``kinematic=True`` to :func:`turn_to`) each control step moves the base as
its drive would in free space, without a physics step, wherever ``clear`` says nothing movable
could be in the way, and under physics elsewhere (docs/design.md, "Simulation cost"). Metres
travelled are measured from the base poses the simulator reports, not from the waypoints.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["NAVIGATION_MODES", "MotionResult", "base_pose", "drive_along", "hold", "step_base", "step_base_kinematic", "turn_to"]


NAVIGATION_MODES = ("physical", "kinematic")
"""How the skills move the base: "physical" under physics every control step; "kinematic" put
along the planned path without physics, under physics only near movable things."""


@dataclass(frozen=True)
class MotionResult:
    """What a motion did: metres the base travelled, control steps used, whether it arrived."""

    traversal_m: float
    steps: int
    reached: bool
    final_pose: tuple[float, float, float]


def base_pose(env) -> np.ndarray:
    """(x, y, yaw) of the agent base."""
    agent = env.unwrapped.agent
    if hasattr(agent, "base_pose2d"):  # the MoPOR base: a direct CPU-sim read
        return agent.base_pose2d()[0].astype(float)
    return agent.robot.get_qpos()[0, :3].cpu().numpy().astype(float)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _clamp(x, lo: float, hi: float):
    """``np.clip(x, lo, hi)``'s value for one number (a NaN stays NaN, -0.0 stays -0.0), without
    numpy's dispatch (the drive clamps its turn every control step)."""
    return min(max(x, lo), hi)


# wrappers that only pass a step through (gymnasium's and ManiSkill's registration wrappers):
# below any other wrapper (a recorder that films each step, a user's) every step goes through it
_PASS_THROUGH_WRAPPERS = frozenset({
    ("gymnasium.wrappers.common", "TimeLimit"), ("gymnasium.wrappers.common", "OrderEnforcing"),
    ("gymnasium.wrappers.common", "PassiveEnvChecker"), ("mani_skill.utils.registration", "TimeLimitWrapper"),
})


def _only_pass_through_wrappers(env) -> bool:
    while hasattr(env, "env") and env is not env.unwrapped:
        if (type(env).__module__, type(env).__qualname__) not in _PASS_THROUGH_WRAPPERS:
            return False
        env = env.env
    return True


def step_base(env, target: np.ndarray):
    """One control step toward the base target; the step's observation, or None where the env
    took the lean skill step (no observation: the env does not render on every step then).
    The lean step is taken only under wrappers that pass a step through, so a wrapper that
    watches the steps (e.g. :class:`~mopor_maniskill.eval.video.FrameRecorder`) sees each one."""
    lean = getattr(env.unwrapped, "step_base", None)
    if lean is not None and _only_pass_through_wrappers(env) and lean(target):
        return None
    return env.step(target.astype(np.float32))[0]


def step_base_kinematic(env, target: np.ndarray) -> bool:
    """One control step toward the base target without physics (the env's ``step_base_kinematic``:
    the base moves as its drive would in free space); False where that does not apply (the env
    has none, the GPU sim, or a wrapper that watches every step, which this would bypass): the
    caller then steps physically."""
    kin = getattr(env.unwrapped, "step_base_kinematic", None)
    return kin is not None and _only_pass_through_wrappers(env) and bool(kin(target))


def drive_along(env, waypoints: Sequence[Sequence[float]], speed_m_s: float = 1.0, turn_rad_s: float = 2.0,
                tolerance_m: float = 0.05, max_steps: int = 5000,
                on_step: Callable[[object], None] | None = None,
                clear: Callable[[np.ndarray], bool] | None = None) -> MotionResult:
    """Follow ``waypoints`` [(x, y), ...] with the base; ``on_step(obs)`` sees every control step
    (``obs`` None where no frame was rendered). ``clear``: drive kinematically, see the module
    docstring; ``clear(xy)`` must say whether a base centred at ``xy`` touches nothing movable
    (the waypoints already avoid the map's obstacles). A step is kinematic only where both the
    base and its next target are clear."""
    u = env.unwrapped
    if u.control_mode != "pd_base_pos":
        raise RuntimeError(f"drive_along needs control_mode='pd_base_pos' (env has {u.control_mode!r})")
    dt = 1.0 / u.control_freq
    pose = base_pose(env)
    target = pose.copy()
    travelled = 0.0
    steps = 0
    last = pose[:2].copy()
    for wp in waypoints:
        wp = np.asarray(wp[:2], dtype=float)
        while steps < max_steps:
            delta = wp - target[:2]
            dist = float(np.linalg.norm(delta))
            if dist > 1e-6:
                heading = math.atan2(delta[1], delta[0])
                dyaw = _wrap(heading - target[2])
                max_turn = turn_rad_s * dt
                target[2] = target[2] + float(_clamp(dyaw, -max_turn, max_turn))
                # translate while turning only once roughly facing the way
                if abs(dyaw) < math.radians(60):
                    move = min(dist, speed_m_s * dt)
                    target[:2] = target[:2] + delta / dist * move
            if clear is not None and clear(last) and clear(target[:2]) and step_base_kinematic(env, target):
                obs = None
            else:
                obs = step_base(env, target)
            steps += 1
            p = base_pose(env)
            travelled += float(np.linalg.norm(p[:2] - last))
            last = p[:2].copy()
            if on_step is not None:
                on_step(obs)
            if dist <= 1e-6 and float(np.linalg.norm(p[:2] - wp)) <= tolerance_m:
                break
    p = base_pose(env)
    reached = bool(len(waypoints) == 0 or float(np.linalg.norm(p[:2] - np.asarray(waypoints[-1][:2]))) <= tolerance_m * 2)
    return MotionResult(travelled, steps, reached, (float(p[0]), float(p[1]), float(p[2])))


def turn_to(env, yaw: float, turn_rad_s: float = 2.0, max_steps: int = 200,
            on_step: Callable[[object], None] | None = None, kinematic: bool = False) -> MotionResult:
    """Rotate the base in place to heading ``yaw``; ``kinematic``: without physics (the base is a
    cylinder: turning on the spot sweeps nothing new)."""
    u = env.unwrapped
    dt = 1.0 / u.control_freq
    pose = base_pose(env)
    target = pose.copy()
    steps = 0
    while steps < max_steps:
        dyaw = _wrap(yaw - target[2])
        target[2] += float(_clamp(dyaw, -turn_rad_s * dt, turn_rad_s * dt))
        obs = None if kinematic and step_base_kinematic(env, target) else step_base(env, target)
        steps += 1
        if on_step is not None:
            on_step(obs)
        if abs(_wrap(yaw - base_pose(env)[2])) < 0.03:
            break
    p = base_pose(env)
    return MotionResult(0.0, steps, abs(_wrap(yaw - p[2])) < 0.05, (float(p[0]), float(p[1]), float(p[2])))


def hold(env, steps: int, on_step: Callable[[object], None] | None = None):
    """Keep the base where it is for ``steps`` control steps (lets physics settle)."""
    target = base_pose(env)
    obs = None
    for _ in range(steps):
        obs = step_base(env, target)
        if on_step is not None:
            on_step(obs)
    return obs
