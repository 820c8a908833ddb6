"""Kinematic navigation moves the base as its drive does under physics, and drives under physics
near anything movable (docs/design.md, "Simulation cost")."""

import gymnasium as gym
import numpy as np
import pytest

from mopor_maniskill.core.navgrid import M2D
from mopor_maniskill.skills import motion
from mopor_maniskill.skills.scene import movable_clearance

pytestmark = pytest.mark.sim




def _count_physical(env):
    u = env.unwrapped
    lean = u.step_base
    calls = []

    def counted(target):
        calls.append(1)
        return lean(target)

    u.step_base = counted
    return calls


def _free_path(env, length_m: float = 1.2):
    """Waypoints of a planned path from the base to a free point about ``length_m`` away."""
    grid = M2D.from_episode(env.unwrapped.episode_spec)
    p = motion.base_pose(env)
    for a in np.linspace(0, 2 * np.pi, 16, endpoint=False):
        goal = (float(p[0] + length_m * np.cos(a)), float(p[1] + length_m * np.sin(a)))
        if grid.is_free(goal):
            path = grid.geodesics.path((float(p[0]), float(p[1])), goal)
            if path.reachable:
                return [tuple(w) for w in path.waypoints]
    raise AssertionError("no free point near the start")


def _drive(env, kinematic: bool):
    wps = _free_path(env)
    clear = movable_clearance(env) if kinematic else None
    traj = []
    r = motion.drive_along(env, wps, max_steps=300, clear=clear, on_step=lambda obs: traj.append(motion.base_pose(env)))
    t = motion.turn_to(env, 1.0, kinematic=kinematic)
    return r, t, np.asarray(traj), motion.base_pose(env)


def test_a_kinematic_drive_follows_the_physical_drive_within_two_centimetres(make_small_env):
    phys_env, kin_env = make_small_env(), make_small_env()
    phys = _drive(phys_env, False)
    calls = _count_physical(kin_env)
    kin = _drive(kin_env, True)
    assert not calls  # no physics step
    assert kin[0].reached and phys[0].reached
    assert abs(kin[0].steps - phys[0].steps) <= 0.05 * phys[0].steps
    assert abs(kin[0].traversal_m - phys[0].traversal_m) < 0.01 * phys[0].traversal_m
    # the same curve: every point of one within 2 cm of the other (the turn-to-translate
    # coupling of the physical base, which the per-joint model leaves out, is the difference)
    gap = np.linalg.norm(kin[2][:, None, :2] - phys[2][None, :, :2], axis=2)
    assert max(gap.min(1).max(), gap.min(0).max()) < 0.02
    assert abs(kin[1].steps - phys[1].steps) <= 2
    np.testing.assert_allclose(kin[3], phys[3], atol=0.02)
    phys_env.close(), kin_env.close()


def test_the_base_is_driven_under_physics_next_to_an_object_on_the_floor(make_small_env):
    env = make_small_env()
    u = env.unwrapped
    p = motion.base_pose(env)
    wps = _free_path(env)
    end = np.asarray(wps[-1])
    oid = u.episode_spec.objects[0].id
    u.attach(oid)
    u.detach((float(end[0]), float(end[1]), u.episode_spec.object(oid).size[2] / 2 + 0.01))  # on the floor, in the way
    motion.hold(env, 20)
    clear = movable_clearance(env)
    assert not clear(end) and clear((p[0], p[1]))
    calls = _count_physical(env)
    motion.drive_along(env, wps, max_steps=200, clear=clear)
    assert calls  # the last stretch, within reach of the object, ran under physics
    env.close()


def test_an_open_door_keeps_the_base_under_physics_near_it(make_small_env):
    env = make_small_env()
    u = env.unwrapped
    rec = next(r for r in u.episode_spec.receptacles if r.articulated and any(j.kind == "revolute" for j in r.joints))
    front = rec.pose.transform(0.0, -rec.size[1] / 2 - 0.3)
    assert movable_clearance(env)(front)  # closed: nothing in the way
    u.set_receptacle_open(rec.id, 1.0)
    motion.hold(env, 40)
    assert not movable_clearance(env)(front)
    env.close()


def test_under_a_wrapper_that_watches_the_steps_every_step_is_physical(make_small_env):
    class Counting(gym.Wrapper):
        n = 0

        def step(self, action):
            self.n += 1
            return self.env.step(action)

    env = Counting(make_small_env())
    r = motion.drive_along(env, _free_path(env), max_steps=200, clear=lambda xy: True)
    assert r.steps > 0 and env.n == r.steps
    env.close()
