"""Headless evaluation (DESIGN.md §2, §6): Algorithm 1 in ManiSkill, methods, CSV rows, summaries.

- :mod:`.rows` ``EpisodeRow``: one CSV row per (episode, method), the columns of DESIGN.md §6.
- :mod:`.task` ``EvalTask`` / ``run_task``: one (episode, method) run; never raises, errors are rows.
- :mod:`.runner` Algorithm 1 wired from env, perception, policies and skills.
- :mod:`.methods` the method registry (ours, ours-gt, ours-rs, ours-ge, ours-hp, oracle).
- :mod:`.results`, :mod:`.summary`, :mod:`.shards`, :mod:`.merge`: CSV I/O, resume, Table 1.
- :mod:`.backends`: local processes (default) and Ray.
"""
