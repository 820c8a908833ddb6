"""Headless evaluation (docs/design.md, Evaluation): Algorithm 1 in ManiSkill, methods, CSV rows, summaries.

- :mod:`.runner` ``EpisodeRunner``: Algorithm 1 wired from env, perception, policies and skills.
- :mod:`.searchers` search strategies (uodm, random, coverage, oracle) behind one protocol.
- :mod:`.ledgers` the runner's bookkeeping; :mod:`.resolution` collision resolution inputs;
  :mod:`.oracle_queue` the full-knowledge oracle as an episode planner.
- :mod:`.records` decisions, step records and the episode outcome (metric inputs from the steps).
- :mod:`.methods` the method registry (ours, ours-gt, ours-rs, ours-ge, ours-hp, oracle; or module:ATTRIBUTE).
- :mod:`.config` ``EvalConfig``; :mod:`.task` ``EvalTask`` / ``run_task``; :mod:`.episode_task` one task end to end.
- :mod:`.rows` ``EpisodeRow``: one CSV row per (episode, method).
- :mod:`.results`, :mod:`.summary`, :mod:`.shards`, :mod:`.merge`: CSV I/O, resume, Table 1.
- :mod:`.backends`: local processes (default) and Ray.
"""
