"""Planning: design sections (:mod:`.section`), the workspace and coverage (:mod:`.workspace`), the head's
clearance in closed form (:mod:`.fit`), path timing (:mod:`.timing`) and plans with no over-cut
(:mod:`.plan`, :mod:`.plan_options`).  Planning needs the kinematics only; it never touches the cutting
loads (:mod:`roadheader.cutting`)."""
