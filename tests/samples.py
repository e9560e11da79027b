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
