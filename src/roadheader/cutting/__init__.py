"""Cutting: what cutting costs: the rock (:mod:`.rock`), the rock surface as it is cut (:mod:`.surface`),
the compiled cutting kernel (:mod:`.kernel`) and the loads of a run (:mod:`.loads`).  Sections and plans
are :mod:`roadheader.planning`'s."""
