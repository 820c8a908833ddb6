"""What one episode of a method leaves behind: its decisions, its step records, its outcome.

The metric inputs of a CSV row (steps, search attempts, unseen objects found, metres driven)
are computed from the step records, never counted by hand elsewhere (docs/design.md, Metrics).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from mopor_maniskill.core.collision import CollisionResolution
from mopor_maniskill.core.planning import Action, PlanningState
from mopor_maniskill.core.status import EpisodeFailure, SkillStatus, tagged

__all__ = ["Decision", "EpisodeOutcome", "StepRecord"]


@dataclass(frozen=True)
class Decision:
    """One planning decision: what the planner saw and chose.

    ``candidates``: unseen object id -> ranked ``(receptacle id, score)`` (UODM scores; 0 for
    random order). ``resolution``: collision resolution of the visible objects (swaps, blocked
    goals, CEM buffers).
    """

    state: PlanningState
    resolution: CollisionResolution | None
    candidates: dict[str, tuple[tuple[str, float], ...]]
    action: Action
    planning_s: float


@dataclass(frozen=True)
class StepRecord:
    """One executed high-level step (a pick-place, a buffer move, a search or a coverage look).

    ``reason`` says why a failed step failed; on a successful step it is empty, or a note on
    what was left undone (``"placed; left open (...)"``: the receptacle would not close again).
    ``found``: objects unseen at the start of the episode that this step brought into view;
    ``lost``: objects known before the step that it left unseen (a failed carry that put its
    object down out of view). ``failures``: the status codes of the skills that failed, in
    order (empty on success); rules read these, never ``reason``. ``attempts``: the search
    attempts a search step counts in EOD's N_SV̄ (1 for a receptacle search; a frontier look
    counts one per goal the exploration policy issues, docs/design.md, Metrics); unused by the
    other kinds. A step is one step of N_S whatever its attempts.
    """

    index: int
    kind: str
    object_id: str
    target: str
    success: bool
    reason: str
    traversal_m: float
    found: tuple[str, ...] = ()
    searched_empty: tuple[str, ...] = ()
    path: tuple[tuple[float, float], ...] = ()
    failures: tuple[SkillStatus, ...] = ()
    lost: tuple[str, ...] = ()
    attempts: int = 1

    @property
    def status(self) -> SkillStatus:
        """The first failing skill's code, ``OK`` for a successful step."""
        return self.failures[0] if self.failures else SkillStatus.OK


@dataclass
class EpisodeOutcome:
    """Everything a CSV row needs, plus the step trace.

    ``failure`` is the code of why the episode failed (None while nothing went wrong); ``error``
    holds the human-readable text, each part headed by its code in brackets.
    """

    success: bool = False
    num_misplaced: int = -1
    exploration_m: float = 0.0
    perception_s: float = 0.0
    planning_s: float = 0.0
    skills_s: float = 0.0
    wall_s: float = 0.0
    error: str = ""
    failure: EpisodeFailure | None = None
    goal_missed: tuple[str, ...] = ()
    """Episode objects the goal-state exploration never perceived (their goals stay unknown)."""
    unseen_start: frozenset[str] = frozenset()
    """The objects unseen in the first view of the current state."""
    steps: list[StepRecord] = field(default_factory=list)

    # ----------------------------------------------------------- metric inputs, from the steps
    @property
    def n_unseen_start(self) -> int:
        return len(self.unseen_start)

    @property
    def n_steps(self) -> int:
        return len(self.steps)

    @property
    def n_search_attempts(self) -> int:
        return sum(s.attempts for s in self.steps if s.kind == "search")

    @property
    def traversal_m(self) -> float:
        return float(sum(s.traversal_m for s in self.steps))

    @property
    def n_unseen_found(self) -> int:
        """Objects unseen at the start that are in view (or known) at the end: the last of a
        step's ``found`` / ``lost`` decides for each."""
        state: dict[str, bool] = {}
        for s in self.steps:
            for oid in s.found:
                state[oid] = True
            for oid in s.lost:
                state[oid] = False
        return sum(v for oid, v in state.items() if oid in self.unseen_start)

    def fail(self, code: EpisodeFailure, message: str) -> None:
        """Record a failure: the first code is the episode's ``failure``; ``error`` gains
        ``[code] message``."""
        if self.failure is None:
            self.failure = code
        part = tagged(code, message)
        self.error = f"{self.error}; {part}" if self.error else part
