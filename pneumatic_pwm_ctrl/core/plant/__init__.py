"""
The plant (paper Sec. II, MODEL.md s.2): the simulated cylinder and its flows.

``cylinder`` integrates the valves, chambers and piston (compiled RK4 kernels) and reads
the sensors; ``flow`` is the valve mass-flow law (ISO 6358 form, laminar branch near
equal pressures); ``measurement`` is one sensor sample; ``description`` the actuator as a
URDF made from the rig parameters.  Nothing here knows a law or a node.
"""
