"""The magnitudes a machine can have: every length, time, rate and acceleration that enters the model is checked
against these bounds, so that no computation overflows and no absurd value (a typo's 1e300) passes silently.

They are generous -- a kilometre-long boom, a head at 10^4 rad/s -- so they never reject a real machine; their
purpose is that products of them stay far below the float64 range (about 1e308): a position times an angular
acceleration is at most 1e6 * 1e8 = 1e14 mm/s^2.
"""

#: Any length, stroke or coordinate of a machine part or of a section, mm (1 km).
MAX_LENGTH = 1e6
#: Any angle, rad (a head turning for years stays below it).
MAX_ANGLE = 1e9
#: Any duration or time, s (about 115 days).
MAX_TIME = 1e7
#: Any linear rate, mm/s (1 km/s).
MAX_LINEAR_RATE = 1e6
#: Any linear acceleration, mm/s^2.
MAX_LINEAR_ACCEL = 1e9
#: Any angular rate, rad/s.
MAX_ANGULAR_RATE = 1e4
#: Any angular acceleration, rad/s^2.
MAX_ANGULAR_ACCEL = 1e8
#: The smallest length that can be a divisor (the slew pinion radius), mm.
MIN_DIVISOR_LENGTH = 1e-3
#: The most picks one machine may carry.
MAX_PICKS = 10_000
#: Any mass, kg, and any principal moment of inertia, kg m^2.
MAX_MASS = 1e7
MAX_INERTIA = 1e9
#: Any force on one pick, N (a hundred thousand tonnes-force), and any moment of forces, N m (MAX_PICKS such
#: forces at MAX_LENGTH).
MAX_FORCE = 1e9
MAX_MOMENT = 1e16
#: Any gravity, m/s^2 (a thousand times the Earth's).
MAX_GRAVITY = 1e4
#: Any rock strength, MPa; the least is far below the softest coal or clay (about 1 MPa and 0.02 MPa), so that
#: no force formula that divides by a strength overflows (``ucs = 1e-300`` gave infinite pick forces).
MIN_STRENGTH, MAX_STRENGTH = 1e-3, 1e4
