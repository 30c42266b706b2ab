"""
What may reach a valve (MODEL.md s.11): checks, the guarded law and arming.

``validation`` checks the inputs (finite values, duty vectors, valve commands) and
holds the input watchdog; ``guard`` has the safe state M1 and its fault codes, the stamp
gates, sensor plausibility, soft limits and the return drive, the reference watchdog,
and the law wrapped in all of them (GuardedLaw); ``arming`` decides when a valve command
may reach the valves at all.
"""
