"""Task planners for rearrangement (docs/design.md, "Task planners"): the planning MDP, the
Directed State Graph, the DSG-CQL Q-network planner, the ``hp`` / ``nearest`` / ``random``
baselines and the ``oracle``.

- :mod:`.mdp` ``RearrangementMDP``, :mod:`.episode_mdp` ``mdp_from_episode`` (the MDP of a
  benchmark episode), :mod:`.generator` random configurations
- :mod:`.dsg` the DSG (``build_dsg``, ``DSGArrays.to_data`` -> torch-geometric ``Data``)
- :mod:`.gnn` ``DSGQNet``; :mod:`.cql` the masked per-graph CQL loss; :mod:`.train` training
  (options :mod:`.train_args`, behaviour data :mod:`.data`, on Ray :mod:`.distributed`)
- :mod:`.policy` ``DSGCQLPlanner`` (greedy Q); :mod:`.lookahead` ``QBeamPlanner`` (beam over Q)
- :mod:`.baselines`, :mod:`.oracle` (Held-Karp / OR-Tools / assignment bound)
- :mod:`.registry` ``make_planner(name)``; :mod:`.bench` ``mopor planner bench``
"""
