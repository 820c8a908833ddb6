"""Every registered planner produces a valid, complete plan on random instances."""

import numpy as np
import pytest
import torch
from mopor_maniskill.policies.planner.episode_mdp import mdp_from_episode
from mopor_maniskill.policies.planner.generator import FULL, PARTIAL, TRAIN, random_mdp
from mopor_maniskill.policies.planner.mdp import run_episode
from mopor_maniskill.policies.planner.registry import (
    RegistryError,
    make_planner,
    planner_names,
    register,
)

from mopor_maniskill.core.default_episode import default_episode
from mopor_maniskill.core.navgrid import M2D, GeodesicDistance


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    # small graphs: extra threads only add contention on a shared 2-core machine
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


CONFIGS = {"full": FULL, "partial": PARTIAL, "train-rooms": TRAIN}


@pytest.mark.parametrize("name", [n for n in planner_names() if n != "oracle"])
@pytest.mark.parametrize("cfg", list(CONFIGS))
def test_planner_completes_random_instances(name, cfg):
    planner = make_planner(name)
    for e in range(2):
        mdp = random_mdp(CONFIGS[cfg], np.random.default_rng([7, e]), 12)
        r = run_episode(mdp, planner, seed=e)
        assert r["success"], (name, cfg, e, r)
        assert r["n_invalid"] == 0
        assert r["n_steps"] >= mdp.n  # one pick-place per object at least


def test_planners_run_on_an_episode_spec_with_geodesics():
    spec = default_episode(seed=1)
    mdp = mdp_from_episode(spec, GeodesicDistance(M2D.from_episode(spec)))
    assert mdp.n == len(spec.objects)
    for name in ("dsg-cql", "hp", "nearest"):
        r = run_episode(mdp, make_planner(name))
        assert r["success"] and np.isfinite(r["ttl_m"]), name


def test_registry_rejects_duplicates_and_unknown_names():
    with pytest.raises(RegistryError, match="already registered"):
        register("hp", lambda **_: None)
    with pytest.raises(RegistryError, match="unknown planner"):
        make_planner("no-such-planner")
