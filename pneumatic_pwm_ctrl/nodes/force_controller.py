"""
force_controller: the master's force switching law, 3 or 7 modes (core.laws.force).

Inputs: joint_states, pressure_p, pressure_n, load_cell and force_reference (tau_d
in wrench.force.x), all stamped t_k; output: duty_cycle (one mode per sample) and
controller_state [u, s, f, b6, b7, profile] (here s = s_f, f = filtered e_f).
Thresholds and gains (force.*) change live; the filter and differentiators keep
their state.  Safety (soft limits, sensor and reference watchdogs, ``~/clear_fault``):
nodes/controller_base.py.
"""

from .controller_base import ControllerNode
from .inputs import parse_force
from .spin import run_node


class ForceControllerNode(ControllerNode):
    """The force_controller node."""

    def __init__(self, **node_kwargs):
        from geometry_msgs.msg import WrenchStamped
        super().__init__('force_controller', WrenchStamped, 'force_reference', parse_force,
                         **node_kwargs)

    def hold_reference(self, meas):
        """
        Return the hold of a silent force reference (the slave side gone): tau_d = 0.

        The master follows the hand freely until the hold ends in duty M1, which the
        hand feels as a stop.
        """
        return 0.0


def main(argv=None):
    """Run the force_controller node."""
    return run_node(ForceControllerNode, 'force_controller', __doc__.strip().splitlines()[0],
                    argv)


if __name__ == '__main__':
    import sys
    sys.exit(main())
