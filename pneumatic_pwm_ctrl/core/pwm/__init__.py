"""
PWM of the on/off valves (paper Table I, Sec. IV end; MODEL.md s.1, s.5).

``modes`` holds the nine functional valve modes M1..M9 and their valve states;
``scheduler`` turns a duty-cycle 9-vector into valve states slot by slot (largest-
remainder quantisation, switch-minimising order, optional error carry and delay
compensation).
"""
