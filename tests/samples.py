"""Sample input files shared by the tests."""

#: A machine file with the paper's geometry and two picks: one named "a", one unnamed (so named "2").
MACHINE = """
name = "two-picks"
[geometry]
l_Z = 1270.0
l_J = 696.0
r2 = [1360.0, 165.0, 0.0]
r3 = [20.0, -510.0, 0.0]
r4 = [-618.0, -461.0, 0.0]
pinion_radius = 1500.0
[[picks]]
name = "a"
r1 = [79.0, 591.0, 515.0]
[[picks]]
r1 = [0.0, 600.0, -515.0]
"""


def with_picks(machine, r1, names=None):
    """``machine`` with these explicit picks instead of its own (and no generated head)."""
    import numpy as np

    from roadheader.model import Picks

    r1 = np.asarray(r1, dtype=float)
    names = tuple(names) if names is not None else tuple(f"p{j}" for j in range(len(r1)))
    return machine.replace(picks=Picks.explicit(names, r1), head=None)
