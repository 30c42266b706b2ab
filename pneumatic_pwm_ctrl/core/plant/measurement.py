"""One sensor sample of an actuator: what the rig's sensors read at time t."""

from collections import namedtuple

Measurement = namedtuple('Measurement', 't y p_p p_n force tau velocity')
Measurement.__doc__ = """What the rig's sensors read at time t.

y: LVDT position (m); p_p, p_n: chamber pressures (Pa abs); force: load cell, the
external force on the piston along +y (N); tau: actuator force from the measured
pressures (N); velocity: the simulator's true velocity (logging only, no law uses it).
"""
