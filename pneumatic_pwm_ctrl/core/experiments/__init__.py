"""
The paper's experiments as data, and how a run is scored (EXPERIMENTS.md, MODEL.md s.10).

``scenarios`` holds E1-E7 (reference, disturbance, duration, parameter groups per
namespace); ``references`` the reference trajectories (steps, sines, sawtooth, file tables,
with their derivatives up to y_d'''); ``metrics`` the one metric set (RMS error, TNSS, safe state,
teleoperation) the runner, the bag summary and the report share.
"""
