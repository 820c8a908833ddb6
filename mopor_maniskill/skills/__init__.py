"""Scripted skills that drive MoPOR-Rearrange-v1 (``control_mode="pd_base_pos"``).

- :mod:`.motion`: base motion along waypoints through the position controller
- :mod:`.primitives`: ``navigate``, ``open_receptacle`` / ``close_receptacle``, ``pick``,
  ``place``, ``look``; each returns a :class:`~mopor_maniskill.core.world_model.SkillResult`
- :mod:`.explore`: goal-state exploration feeding the perception pipelines (``O``, ``R``)
- :mod:`.tidy`: a scripted tidy with ground-truth positions (``mopor skills check``)
- :mod:`.scene`: the simulator geometry the skills use (supports, joint states, stand points)
"""
