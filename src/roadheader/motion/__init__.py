"""How the actuators move: motion profiles (:mod:`.profiles`), scenarios (:mod:`.scenario`), and their runs
through the kinematics (:mod:`.simulation`)."""
