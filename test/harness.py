"""The graph harness of the tests: pneumatic_pwm_ctrl.launcher.harness (benches use it too)."""

from pneumatic_pwm_ctrl.launcher import harness as _harness

globals().update({k: v for k, v in vars(_harness).items() if not k.startswith('__')})
