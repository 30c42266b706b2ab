"""
Force-position bilateral teleoperation (paper Sec. V-C, MODEL.md s.8, s.14).

``link`` couples master and slave (the slave follows the master's position, the master
is driven to the slave's force); ``channel`` is the network between the sites (delay,
jitter, loss on the sample clock); ``passivity`` the time-domain passivity observer and
controller on the link; ``operator`` the simulated hand on the master.
"""
