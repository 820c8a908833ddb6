"""ManiSkill side of mopor-maniskill: the agent, the apartment scene builder and the env.

Importing this package registers the ``mopor_base`` agent and the ``MoPOR-Rearrange-v1`` env.
"""

from .agents.mobile_base import MoPORBase
from .envs.rearrange import MoPORRearrangeEnv

__all__ = ["MoPORBase", "MoPORRearrangeEnv"]
