"""Unit conversions between the model's units (mm, s, rad, N) and the SI units of the dynamics (m)."""

#: Metres per millimetre: lengths, velocities and accelerations in mm (the kinematics) times MM are in m.
MM = 1e-3
