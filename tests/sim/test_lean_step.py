"""The skills' lean control step is the physics of ``env.step``, and a wrapper that watches the
steps still sees every one (docs/design.md, "Simulation cost")."""

import gymnasium as gym
import numpy as np
import pytest

from mopor_maniskill.skills import motion

pytestmark = pytest.mark.sim




def _drive_and_carry(env):
    u = env.unwrapped
    p = motion.base_pose(env)
    u.attach(u.episode_spec.objects[0].id)
    r = motion.drive_along(env, [(p[0] + 0.6, p[1]), (p[0] + 0.6, p[1] + 0.4)], max_steps=200)
    motion.turn_to(env, 1.0)
    q = motion.base_pose(env)
    u.detach((q[0] + 0.4, q[1], 0.9))
    motion.hold(env, 30)
    pos = np.concatenate([v for _, v in sorted(u.object_positions().items())])
    out = (r, u.agent.robot.get_qpos().numpy().copy(), pos, int(u.elapsed_steps))
    env.close()
    return out


class _Counting(gym.Wrapper):
    def __init__(self, env):
        super().__init__(env)
        self.n = 0

    def step(self, action):
        self.n += 1
        return self.env.step(action)


def test_the_lean_step_moves_the_base_and_a_carried_object_exactly_as_env_step(make_small_env):
    lean = _drive_and_carry(make_small_env())
    env = make_small_env()
    env.unwrapped.step_base = lambda target: False  # every control step through env.step
    full = _drive_and_carry(env)
    assert lean[0] == full[0]
    np.testing.assert_array_equal(lean[1], full[1])
    np.testing.assert_array_equal(lean[2], full[2])
    assert lean[3] == full[3]  # elapsed_steps counts the lean steps too


def test_a_wrapper_that_watches_the_steps_sees_every_control_step(make_small_env):
    env = _Counting(make_small_env())
    p = motion.base_pose(env)
    r = motion.drive_along(env, [(p[0] + 0.5, p[1])], max_steps=100)
    assert r.steps > 0 and env.n == r.steps
    env.close()


def test_the_lean_view_is_the_camera_part_of_get_obs(make_small_env):
    # the skills render a processed view with render_view(): the same arrays get_obs() gives
    env = make_small_env()
    u = env.unwrapped
    p = motion.base_pose(env)
    motion.drive_along(env, [(p[0] + 0.4, p[1])], max_steps=60)
    lean, full = u.render_view(), u.get_obs()
    assert set(lean) == {"sensor_param", "sensor_data"}
    for part in ("sensor_param", "sensor_data"):
        for cam, data in full[part].items():
            assert set(lean[part][cam]) == set(data)
            for key, value in data.items():
                np.testing.assert_array_equal(lean[part][cam][key].numpy(), value.numpy())
    env.close()
