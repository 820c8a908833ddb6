"""Status codes: what a skill, a step, an episode or a validation check ended with.

Rules (the stuck-base rule, the generator's retry of an unreachable layout, the step-limit
verdict) key on these codes, never on the wording of a message: the message beside a code is
for people and may change freely. Codes are ``str`` enums, so they serialise as their value
(``"nav_short"``) and the CSV's ``error`` column carries them in brackets
(``"[step_limit] step limit 50 reached"``) for counting failures by kind. See docs/design.md,
"Failure codes".
"""

from __future__ import annotations

import re
from enum import Enum

__all__ = ["EpisodeFailure", "OutputProblem", "ProblemCode", "SkillStatus", "failure_codes", "tagged"]


class SkillStatus(str, Enum):
    """How one skill call (:class:`~mopor_maniskill.core.world_model.SkillResult`) ended."""

    OK = "ok"
    NAV_NO_PATH = "nav_no_path"
    """No drivable path to the target (or no stand point from which it is within reach)."""
    NAV_SHORT = "nav_short"
    """The drive stopped short of its goal (the base was blocked on the way)."""
    OUT_OF_REACH = "out_of_reach"
    """The receptacle, object or place target is farther than the arm reaches."""
    JOINT_STALLED = "joint_stalled"
    """An open or close stopped before its joints reached the target fraction."""
    NOT_ARTICULATED = "not_articulated"
    """Open or close asked of a receptacle (or joint) that has no such joint."""
    UNKNOWN_OBJECT = "unknown_object"
    HOLDING_OTHER = "holding_other"
    """Pick while already holding something, or place of an object that is not held."""
    INSIDE_CLOSED = "inside_closed"
    """The object (pick) or the target (place) is inside a closed container."""
    TARGET_OCCUPIED = "target_occupied"
    """Another object stands where the place would put this one."""
    PLACE_OFF_TARGET = "place_off_target"
    """The object was released but settled too far from the target, or kept moving."""
    NO_BUFFER = "no_buffer"
    """No free spot was found to put an object down (buffer or stash)."""
    GOAL_BLOCKED = "goal_blocked"
    """The goal is still taken after the moves allowed to clear it."""


class EpisodeFailure(str, Enum):
    """Why an episode row failed (the code in brackets at the head of its ``error``)."""

    STEP_LIMIT = "step_limit"
    """The high-level step limit was reached with objects still misplaced."""
    BASE_STUCK = "base_stuck"
    """Several steps in a row stopped short without moving the base."""
    GAVE_UP = "gave_up"
    """Some objects were given up (never found, or their carries kept failing)."""
    NOT_AT_GOAL = "not_at_goal"
    """The run ended with objects the scorer finds away from their goals."""
    GOAL_MISSED = "goal_missed"
    """The goal-state exploration never perceived some objects (their goals stay unknown)."""
    CRASH = "crash"
    """An exception inside the episode (the traceback's last frames are in the message)."""
    ENV_FAILED = "env_failed"
    """The episode could not be generated, loaded, or its env built and reset."""
    WORKER_FAILED = "worker_failed"
    """The worker running the task died, or the task function failed outside the episode."""


class ProblemCode(str, Enum):
    """What an episode validation check (:mod:`mopor_maniskill.benchmark.validate`) found."""

    SCHEMA = "schema"
    NO_FILES = "no_files"
    TAG_MISMATCH = "tag_mismatch"
    """A tag (counts, observability, swaps, blocked goals) disagrees with the placements."""
    START_NOT_FREE = "start_not_free"
    """The agent start is not on free floor."""
    UNREACHABLE = "unreachable"
    """A room, receptacle or object cannot be reached from the agent start."""
    UNSTABLE = "unstable"
    """An object moved when physics ran (it does not rest where it was put)."""


class OutputProblem(str, Enum):
    """Why a command refuses an output path before doing any work
    (:class:`~mopor_maniskill.core.output_paths.OutputPathError`)."""

    IS_DIRECTORY = "is_directory"
    """A file is to be written where a directory already is."""
    NOT_A_DIRECTORY = "not_a_directory"
    """A folder is to be written where a file (or something else) already is."""
    PARENT_NOT_DIRECTORY = "parent_not_directory"
    """A folder above the path is a file: nothing can be made beneath it."""
    NOT_WRITABLE = "not_writable"
    """The nearest existing folder above the path cannot be written by this user."""
    SHIPPED = "shipped"
    """The path is a tracked file shipped with the project (trained weights) and the command was
    not told explicitly to replace it."""


_TAG = re.compile(r"\[([a-z_]+)\]")


def tagged(code: Enum, message: str) -> str:
    """``message`` headed by its code in brackets, as the CSV's ``error`` column stores it."""
    return f"[{code.value}] {message}" if message else f"[{code.value}]"


def failure_codes(error: str) -> list[str]:
    """The codes in an ``error`` text (in order), for counting failed rows by kind."""
    return _TAG.findall(error or "")
