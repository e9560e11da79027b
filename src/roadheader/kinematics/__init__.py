"""Motion: the lift-cylinder loop, the chain of links (NumPy and compiled), forward and inverse kinematics.

Modules: :mod:`.loop` (theta2, theta4 and their rates from l_Y), :mod:`.chain` (the six links, NumPy),
:mod:`.kernel` (the same compiled, with the picks), :mod:`.model` (derived constants and buffers for the
1 kHz path), :mod:`.reference` (the paper's own pick equations), :mod:`.forward`, :mod:`.inverse`,
:mod:`.verification` (finite-difference checks).
"""
