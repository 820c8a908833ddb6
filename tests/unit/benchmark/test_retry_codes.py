"""The generator drops an attempt on a validation problem's code, never on its wording."""

import dataclasses

import pytest

from mopor_maniskill.benchmark import validate
from mopor_maniskill.benchmark.generator import GeneratorConfig, generate_episode
from mopor_maniskill.benchmark.validate import Problem, check_episode
from mopor_maniskill.core.episode import Pose2D
from mopor_maniskill.core.status import ProblemCode

# single-room-5, seed 4, episode 0: attempts 0 and 1 both make a valid episode (mopor-gen/6)
SPLIT, SEED, INDEX = "single-room-5", 4, 0
TWO_TRIES = GeneratorConfig(max_attempts=2)


def _first_check_adds(monkeypatch, problem: Problem) -> None:
    """The generator's first validation of an attempt also reports ``problem``."""
    real = validate.check_episode
    calls = []

    def check(spec, source="<episode>"):
        calls.append(source)
        return real(spec, source) + ([problem] if len(calls) == 1 else [])

    monkeypatch.setattr(validate, "check_episode", check)


def test_the_first_attempt_makes_the_episode():
    assert generate_episode(SPLIT, SEED, INDEX, TWO_TRIES).generator["attempt"] == "0"


@pytest.mark.parametrize("code", [ProblemCode.UNREACHABLE, ProblemCode.START_NOT_FREE])
def test_a_reachability_code_drops_the_attempt_whatever_its_wording(monkeypatch, code):
    _first_check_adds(monkeypatch, Problem("attempt", code, "worded as nobody wrote it before"))
    assert generate_episode(SPLIT, SEED, INDEX, TWO_TRIES).generator["attempt"] == "1"


@pytest.mark.parametrize("code", [ProblemCode.TAG_MISMATCH, ProblemCode.UNSTABLE])
def test_other_codes_keep_the_attempt_though_worded_like_reachability(monkeypatch, code):
    _first_check_adds(monkeypatch, Problem("attempt", code, "object x is not reachable from the agent start, "
                                                            "which is not on free floor"))
    assert generate_episode(SPLIT, SEED, INDEX, TWO_TRIES).generator["attempt"] == "0"


def test_a_start_off_the_map_is_reported_by_code():
    spec = generate_episode(SPLIT, SEED, INDEX, TWO_TRIES)
    assert check_episode(spec) == []
    lost = dataclasses.replace(spec, agent_start=Pose2D(-50.0, -50.0, 0.0))
    codes = {p.code for p in check_episode(lost)}
    assert {ProblemCode.START_NOT_FREE, ProblemCode.UNREACHABLE} <= codes


def test_a_problem_prints_its_code_in_brackets():
    assert str(Problem("ep.json", ProblemCode.UNSTABLE, "mug_0 moved 3.0 cm")) == "ep.json: [unstable] mug_0 moved 3.0 cm"
