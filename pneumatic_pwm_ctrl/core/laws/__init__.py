"""
The laws and duty maps (paper Secs. III-V, MODEL.md s.3-7, s.9, s.13).

``registry`` names every law once (family, modes, parameter group, PWM or one mode per
sample) and ``controllers`` builds one from its name; ``model`` is what a controller
sees of the plant (f, b2..b5, E1, eqs. (1)-(9)); ``signals`` the estimator of y', y'';
``position`` the MBC sliding-mode law (eqs. (11)-(18)) and the SC baselines;
``mapping`` the duty maps of Tables II-IV; ``force`` the master's sliding force law;
``stiffness`` the 9-mode pressure-sum map; ``excitation`` the identification's law.
"""
