"""mopor-maniskill: multi-room object rearrangement under partial observability for ManiSkill3.

``import mopor_maniskill`` registers the ``MoPOR-Rearrange-v1`` env with ManiSkill/gymnasium.
Set ``MOPOR_NO_SIM=1`` to skip that (simulator-free tools such as the planner and UODM commands
do so themselves to start faster).
"""

import os as _os

__version__ = "0.1.0"

if _os.environ.get("MOPOR_NO_SIM") != "1":
    from . import tasks as _tasks  # noqa: F401  (registers the env)
