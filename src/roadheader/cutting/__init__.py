"""Cutting: design sections (:mod:`.section`), the workspace and coverage (:mod:`.workspace`), planning
(:mod:`.plan`, :mod:`.plan_options`), and what cutting costs: the rock (:mod:`.rock`), pick forces
(:mod:`.forces`), the rock surface as it is cut (:mod:`.surface`) and the loads (:mod:`.loads`)."""
