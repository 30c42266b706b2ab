"""
Write an offline run (core.loop.experiment.RunResult) as a bag with the graph's topics.

The topics and types are the ROS graph's (docs/INTERFACES.md) inside the namespace
of each actuator (``/actuator``, or ``/master`` and ``/slave``), stamped with the
simulated time, so ``pneumatic_bag_report`` reads an offline bag and a recorded
graph bag the same way.
"""

from . import messages as msg
from .writer import BagWriter


def _write_actuator(bag, ns, t_ns, d, noise, reference_topic):
    pvar = noise ** 2
    for k, tk in enumerate(t_ns):
        tk = int(tk)
        bag.write(f'{ns}/joint_states', tk,
                  msg.joint_state(tk, [d['y'][k]], [d['v_true'][k]], [d['tau'][k]]))
        bag.write(f'{ns}/pressure_p', tk, msg.fluid_pressure(tk, d['p_p'][k], pvar))
        bag.write(f'{ns}/pressure_n', tk, msg.fluid_pressure(tk, d['p_n'][k], pvar))
        bag.write(f'{ns}/load_cell', tk, msg.wrench_x(tk, d['force'][k]))
        r = d['ref'][k]
        if reference_topic == 'reference':
            bag.write(f'{ns}/reference', tk, msg.reference(tk, r[0], r[1], r[2], r[3]))
        else:
            bag.write(f'{ns}/force_reference', tk, msg.wrench_x(tk, r[0]))
        if 'hand_force' in d:
            bag.write(f'{ns}/external_force', tk, msg.wrench_x(tk, d['hand_force'][k]))
        bag.write(f'{ns}/duty_cycle', tk, msg.duty_cycle(d['duty'][k]))
        bag.write(f'{ns}/valve_command', tk, msg.valve_command(d['valves'][k]))
        bag.write(f'{ns}/controller_state', tk, msg.controller_state(
            [d[name][k] for name in msg.CONTROLLER_STATE_LABELS]))


def write_run_bag(path, result, extra_parameters=None):
    """Write ``result`` to a new bag directory at ``path``; return the path."""
    params = {'pneumatic_experiment': {
        'scenario': result.scenario, 'controller': result.controller, 'seed': result.seed,
        'interrupted': result.interrupted, 'wall_s': result.wall_s,
        **{f'plant_seed.{side}': seed for side, seed in result.plant_seeds.items()},
        **{f'{g}.{k}': v for g, vals in result.params.items() for k, v in vals.items()},
        **(extra_parameters or {})}}
    t_ns = (result.t * 1e9).round().astype('int64')
    with BagWriter(path, params) as bag:
        for k, tk in enumerate(t_ns):
            bag.write('/clock', int(tk), msg.clock(int(tk)))
        for name, trace in result.actuators.items():
            plant = result.params.get(f'{name}_plant', result.params.get('plant', {}))
            _write_actuator(bag, f'/{name}', t_ns, trace.data,
                            plant.get('pressure_noise', 0.0),
                            'force_reference' if name == 'master' else 'reference')
    return path
