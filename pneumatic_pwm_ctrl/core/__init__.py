"""
The plain numpy core: plant, laws, PWM and loop, nothing of ROS (docs/MODEL.md).

One subpackage per part of the paper: ``plant`` (Sec. II), ``laws`` (Secs. III-V),
``pwm`` (Table I, Sec. IV), ``teleop`` (Sec. V-C), ``safety``, ``experiments`` (the
scenarios E1-E7 and their metrics) and ``loop`` (the wiring, the runners and clocks);
``params`` is the one parameter table every part reads, ``topics`` the one table of the
messages (type, rate, stamp, fields, units), ``_jit`` the on-demand numba registry.
"""
