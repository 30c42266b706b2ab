"""
The closed loop, its clocks and its runners (MODEL.md s.10-12).

``graph`` is the one table of nodes, topics and the per-sample data flow; ``wiring`` the
loops as data (which node kinds run where); ``assembly`` the block each node kind
builds from its parameter groups; ``experiment`` the offline runner; ``lockstep`` and
``realtime`` the two clocks of the ROS graph without ROS; ``batch`` a population of
plants under recorded commands; ``executors`` in-process, pool or Dask jobs.
"""
