"""mopor-maniskill: multi-room object rearrangement under partial observability for ManiSkill3.

``import mopor_maniskill`` loads none of the subpackages. The simulator (SAPIEN, ManiSkill) is
loaded by :mod:`mopor_maniskill.tasks` only, and importing it is what registers the
``MoPOR-Rearrange-v1`` env (and the ``mopor_base`` agent) with ManiSkill and gymnasium::

    import gymnasium as gym
    import mopor_maniskill.tasks  # noqa: F401  (registers MoPOR-Rearrange-v1)

    env = gym.make("MoPOR-Rearrange-v1", obs_mode="rgb+depth+segmentation")

The simulator-free layers (``core``, ``perception``, ``policies``) never import ``tasks``.
"""

__version__ = "0.1.0"
