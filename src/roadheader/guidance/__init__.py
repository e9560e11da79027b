"""Live guidance (to come): what the machine is doing now, read from a stream of measured states.

Its place in the layers is above planning, cutting and dynamics and below io: it reads them all and nothing of
them reads it.  What will live here:

- state streams: measured actuator states arriving in time order, read through the one state source of
  :mod:`roadheader.motion` (the same chunks the loads and the dynamics read from files);
- estimators: the pose, rates and loads estimated from those states (the kinematics of
  :mod:`roadheader.kinematics`, the loads of :mod:`roadheader.cutting`, the inverse dynamics of
  :mod:`roadheader.dynamics`);
- clearance: the head's distance from the design section as it cuts (:mod:`roadheader.planning`).

Nothing is here yet: the package marks the home, so that the live-guidance issue does not have to guess it.
"""
