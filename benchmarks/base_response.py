"""Identify the base's closed-loop response to ``pd_base_pos`` targets (kinematic navigation's model).

Drives the base of a default MoPOR-Rearrange-v1 episode under physics (CPU sim) with small
target moves that stay clear of furniture, fits per joint (x, y, yaw) the second-order model

    q[k+1] = a1 q[k] + a2 q[k-1] + b0 t[k+1] + b1 t[k]      (t: the target, one per control step)

by least squares, and prints the coefficients, normalised to unit steady-state gain, with the
largest error of the model run open loop over the whole drive and over a second, held-out
drive. The figures belong in ``mopor_maniskill.tasks.agents.mobile_base.BASE_RESPONSE``.

    .venv/bin/python benchmarks/base_response.py
"""

from __future__ import annotations

import numpy as np


def drive(env, profile, scale=(1.0, 0.6, 2.0)):
    from mopor_maniskill.skills import motion

    p0 = motion.base_pose(env)
    target = p0.copy()
    qs, ts = [p0.copy(), p0.copy()], [p0.copy(), p0.copy()]
    for v in profile:
        target = target + v * np.asarray(scale)
        motion.step_base(env, target)
        qs.append(motion.base_pose(env).copy())
        ts.append(target.copy())
    return np.asarray(qs), np.asarray(ts)


def simulate(c, q, t):
    out = [q[0], q[1]]
    for k in range(2, len(q)):
        out.append(c[0] * out[-1] + c[1] * out[-2] + c[2] * t[k] + c[3] * t[k - 1])
    return np.asarray(out)


def main() -> None:
    import gymnasium as gym
    import mopor_maniskill.tasks  # noqa: F401

    env = gym.make("MoPOR-Rearrange-v1", obs_mode="state", control_mode="pd_base_pos")
    env.reset(seed=0)
    env.unwrapped.render_sensors_on_step = False
    fit_profile = [0.05] * 20 + [0.0] * 15 + [-0.05] * 10 + [0.03] * 10 + [0.0] * 10 + [-0.04] * 15 + [0.0] * 20
    held_out = [0.02] * 10 + [0.05] * 6 + [0.0] * 8 + [-0.03] * 12 + [0.0] * 20 + [0.01] * 10 + [-0.01] * 6 + [0.0] * 20
    q, t = drive(env, fit_profile)
    q2, t2 = drive(env, held_out)
    rows = []
    for dim, name in enumerate(("x", "y", "yaw")):
        x, u = q[:, dim], t[:, dim]
        a = np.stack([x[1:-1], x[:-2], u[2:], u[1:-1]], 1)
        c, *_ = np.linalg.lstsq(a, x[2:], rcond=None)
        c[3] += 1.0 - c.sum()  # unit gain: a base held at a target stays there
        err_fit = np.abs(simulate(c, x, u) - x).max()
        err_held = np.abs(simulate(c, q2[:, dim], t2[:, dim]) - q2[:, dim]).max()
        rows.append(tuple(round(float(v), 5) for v in c))
        print(f"{name:>3}: a1={c[0]:.5f} a2={c[1]:.5f} b0={c[2]:.5f} b1={c[3]:.5f}  "
              f"max error fit {err_fit:.2e}, held out {err_held:.2e}")
    print("BASE_RESPONSE =", tuple(rows))
    env.close()


if __name__ == "__main__":
    main()
