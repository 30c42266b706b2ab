"""
valve_driver: four real on/off valves U1..U4 on Linux GPIO (libgpiod v2 bindings).

Subscribes valve_command and drives the GPIO lines ``lines`` (offsets on ``chip``)
with ``active_low`` polarity.  It refuses forbidden combinations (U1&U2 or U3&U4:
supply and exhaust of one chamber open together), wrong lengths and values other
than 0/1, and a watchdog closes every valve (mode M1) when no command came for
``watchdog_timeout`` seconds.  All valves are closed at start and at exit.

Without the ``gpiod`` module or without a /dev/gpiochip* device it refuses to start
with a one-line message and exit status 1.  The logic (validation, polarity,
line mapping, watchdog, arming) is :class:`ValveLogic`, below the GPIO calls, with an
injectable line setter so it is tested on any machine.

Arming (core/safety/arming.py, nodes/arming_node.py): a lifecycle node that starts
inactive with every valve closed; a valid command reaches the lines only while
armed.  ``ros2 lifecycle set /actuator/valve_driver activate`` arms it if the latest
sensor sample (joint_states, pressure_p, pressure_n, at most SAMPLE_MAX_AGE old)
passes core.safety.arming.arm_check (``auto_arm``: by itself at the first plausible one);
``~/emergency_stop`` or true on ``/emergency_stop`` latches 0000 until
``~/clear_emergency_stop``.

``output_clock: external`` (the composed rig stack, core.loop.wiring.rig_position_loop): a
valid command is held and written to the lines only when the process's sample clock
calls :meth:`ValveLogic.release`, which also hands the driver the sensor samples
(no sensor subscriptions then).  ``gpio_backend: external`` drives no GPIO: the
process gives the line setter (``line_sink``; the fake rig of hardware/fake_rig.py).
"""

import glob
import os
import sys
import time

from .common import check_valves

CLOSED = (0, 0, 0, 0)
#: A sensor sample older than this (s, monotonic) does not count for arming.
SAMPLE_MAX_AGE = 0.1


class ValveLogic:
    """
    Validation, polarity, line mapping and watchdog of the valve driver.

    ``setter(levels)`` receives {line offset: physical level 0/1}.  ``clock`` gives
    seconds (monotonic).  ``arming`` (core.safety.arming.Arming or None) gates every write:
    M1 unless armed.  Counters: commands, rejected, watchdog_trips, switches.
    ``command`` writes at once; ``hold`` keeps a valid command for ``release`` (one
    sample clock for sensing and valve output).
    """

    def __init__(self, lines, active_low, watchdog_timeout, setter, clock=time.monotonic,
                 arming=None):
        lines = [int(x) for x in lines]
        if len(lines) != 4 or len(set(lines)) != 4 or min(lines) < 0:
            raise ValueError(f'lines must be 4 distinct non-negative offsets, got {lines}')
        if not watchdog_timeout > 0:
            raise ValueError('watchdog_timeout must be > 0 s')
        self.lines = lines
        self.active_low = bool(active_low)
        self.timeout = float(watchdog_timeout)
        self.setter = setter
        self.clock = clock
        self.state = None
        self.last_command = None
        self.tripped = False
        self.arming = arming
        self.pending = CLOSED
        self.counters = {'commands': 0, 'rejected': 0, 'watchdog_trips': 0, 'switches': 0}
        self._write(CLOSED)

    def levels(self, valves):
        """Return {line: physical level} for logical valve states (active-low inverts)."""
        return {line: (1 - v if self.active_low else v) for line, v in zip(self.lines, valves)}

    def _write(self, valves):
        valves = tuple(int(v) for v in valves)
        if self.arming is not None:
            valves = self.arming.gate(valves)
        if self.state is not None:
            self.counters['switches'] += sum(a != b for a, b in zip(self.state, valves))
        self.setter(self.levels(valves))
        self.state = valves

    def command(self, valves):
        """Apply a valve command; return '' or the reason it was refused (valves unchanged)."""
        reason = self.hold(valves)
        if not reason:
            self._write(self.pending)
        return reason

    def hold(self, valves):
        """Validate a command and keep it for :meth:`release`; '' or why it was refused."""
        reason = check_valves(valves)
        if reason:
            self.counters['rejected'] += 1
            return reason
        self.last_command = self.clock()
        self.tripped = False
        self.counters['commands'] += 1
        self.pending = tuple(int(v) for v in valves)
        return ''

    def release(self, valves=None):
        """Write ``valves`` or the held command (M1 unless armed, or after a trip)."""
        if valves is not None:
            self.pending = tuple(valves)
        self._write(CLOSED if self.tripped else self.pending)

    def check_watchdog(self):
        """Close every valve if commands stopped for longer than the timeout; True if so."""
        if self.tripped or self.last_command is None:
            return False
        if self.clock() - self.last_command > self.timeout:
            self.tripped = True
            self.counters['watchdog_trips'] += 1
            self.pending = CLOSED
            self._write(CLOSED)
            return True
        return False

    def close_all(self):
        """Close every valve (mode M1); a held command is dropped."""
        self.pending = CLOSED
        self._write(CLOSED)


class GpiodLines:
    """The four output lines through the libgpiod v2 Python bindings (physical levels)."""

    def __init__(self, chip, lines, consumer):
        import gpiod
        from gpiod.line import Direction, Value
        self._value = Value
        settings = gpiod.LineSettings(direction=Direction.OUTPUT, output_value=Value.INACTIVE)
        self.request = gpiod.request_lines(chip, consumer=consumer,
                                           config={tuple(int(x) for x in lines): settings})

    def set_levels(self, levels):
        """Set {line: 0/1} physical levels."""
        v = self._value
        self.request.set_values({line: v.ACTIVE if lvl else v.INACTIVE
                                 for line, lvl in levels.items()})

    def release(self):
        """Release the lines."""
        self.request.release()


def gpio_unavailable(chip=None):
    """Return why GPIO cannot be used here ('' if it can)."""
    try:
        import gpiod  # noqa: F401
    except ImportError:
        return ('the gpiod Python bindings (libgpiod v2, pip install gpiod) are not '
                'installed: cannot drive valves')
    chips = glob.glob('/dev/gpiochip*')
    if not chips:
        return 'no GPIO character device (/dev/gpiochip*) on this machine: cannot drive valves'
    if chip and not os.path.exists(chip):
        return f'GPIO chip {chip} does not exist (have {", ".join(sorted(chips))})'
    return ''


class ExternalLines:
    """Lines driven by the process (gpio_backend external): levels go to ``sink``."""

    def __init__(self):
        self.sink = None
        self.levels = {}

    def set_levels(self, levels):
        """Keep {line: level} and hand it to the sink, if any."""
        self.levels = dict(levels)
        if self.sink is not None:
            self.sink(self.levels)

    def release(self):
        """Nothing to release."""


class SensorSample:
    """The latest sensor sample from joint_states, pressure_p, pressure_n (for arming)."""

    def __init__(self):
        self.p_p = self.p_n = None
        self.meas = None
        self.at = None

    def latest(self, now):
        """Return the newest complete sample if at most SAMPLE_MAX_AGE old, else None."""
        if self.at is None or now - self.at > SAMPLE_MAX_AGE:
            return None
        return self.meas


def make_node(**node_kwargs):
    """Return a valve_driver node (rclpy imported here: the logic above needs none)."""
    from rclpy.lifecycle import LifecycleNode

    from .arming_node import ArmingNode
    from .common import data_qos, NodeBase
    from .params import NodeParams
    from ..core.safety.arming import Arming

    class ValveDriver(ArmingNode, NodeBase, LifecycleNode):
        """The valve_driver node."""

        def __init__(self, **node_kwargs):
            super().__init__('valve_driver', **node_kwargs)
            self.setup_common(hardware_id='gpio valves')
            from std_msgs.msg import UInt8MultiArray
            self.p = NodeParams(self, 'valve_driver')
            self.p.on_value = self._on_value
            self.p.on_change = self._on_params
            self.external_clock = self.p['output_clock'] == 'external'
            if self.p['gpio_backend'] == 'external':
                self.gpio = ExternalLines()
            else:
                reason = gpio_unavailable(self.p['chip'])
                if reason:
                    raise ValueError(reason)
                self.gpio = GpiodLines(self.p['chip'], self.p['lines'], self.p['consumer'])
            g = self.p.groups
            arming = Arming(g['rig'], g['arming'], self.p['auto_arm'])
            self.logic = ValveLogic(self.p['lines'], self.p['active_low'],
                                    self.p['watchdog_timeout'], self.gpio.set_levels,
                                    arming=arming)
            qos = data_qos(self.p['clock_mode'])
            from .command_guard import CommandSourceGuard
            self.guard = CommandSourceGuard(self, 'valve_command', self.p['command_source'])
            self.guard.subscription = self.sample_subscription(
                UInt8MultiArray, 'valve_command', self._on_valves, qos,
                event_callbacks=self.guard.event_callbacks())
            self.sensors = SensorSample()
            self.on_command = None      # output_clock external: called with each valid one
            if not self.external_clock:
                self._subscribe_sensors(qos)
            if not self.p.lockstep:
                # On the executor's thread, not the loop thread: if the loop thread
                # hangs, this still closes the valves.
                self.independent_timer(min(0.01, self.logic.timeout / 4), self._watchdog)
            self.setup_arming(arming, lambda: self.sensors.latest(time.monotonic()),
                              self.logic.close_all)

        @property
        def line_sink(self):
            """Return the process's line setter (gpio_backend external)."""
            return getattr(self.gpio, 'sink', None)

        @line_sink.setter
        def line_sink(self, sink):
            self.gpio.sink = sink

        def _subscribe_sensors(self, qos):
            from sensor_msgs.msg import FluidPressure, JointState
            self.sample_subscription(FluidPressure, 'pressure_p',
                                     lambda m: setattr(self.sensors, 'p_p', m.fluid_pressure),
                                     qos)
            self.sample_subscription(FluidPressure, 'pressure_n',
                                     lambda m: setattr(self.sensors, 'p_n', m.fluid_pressure),
                                     qos)
            self.sample_subscription(JointState, 'joint_states', self._on_joint_state, qos)

        def _on_joint_state(self, msg):
            s = self.sensors
            if s.p_p is None or s.p_n is None or len(msg.position) != 1:
                return
            from ..core.plant.measurement import Measurement
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            self.take_sample(Measurement(t, msg.position[0], s.p_p, s.p_n, 0.0, 0.0, 0.0))

        def take_sample(self, meas):
            """Take a sensor sample (core Measurement) for arming."""
            s = self.sensors
            s.meas, s.at = meas, time.monotonic()
            self.observe_sample(meas)

        def release(self, meas=None):
            """Sample clock: take the sensor sample, then write the held command."""
            if meas is not None:
                self.take_sample(meas)
            self.logic.release()

        def _on_params(self, changes):
            self.logic.arming.set_params(changes.get('rig'), changes.get('arming'))

        def _on_value(self, name, value):
            if name == 'watchdog_timeout':
                self.logic.timeout = value

        def _on_valves(self, msg):
            foreign = not self.guard.ok  # a foreign publisher: act on no command
            data = [0, 0, 0, 0] if foreign else list(msg.data)
            if self.external_clock:
                reason = self.logic.hold(data)
                if not reason and self.on_command is not None:
                    self.on_command(self.logic.pending)
            else:
                reason = self.logic.command(data)
            if foreign:
                self.counters.inc('foreign_commands_ignored')
                return
            if reason:
                self.reject(reason)
            else:
                self.counters['samples'] += 1
                self.clear_fault('no_valve_command')

        def _watchdog(self):
            # The valves close here, on the executor's thread; the report goes through
            # the loop thread like every other publish of the node.
            if self.logic.check_watchdog():
                self.on_loop(self.set_fault, 'no_valve_command',
                             f'no valid valve_command for more than '
                             f'{self.logic.timeout:.3f} s: every valve closed')

        def diagnostic_values(self):
            out = super().diagnostic_values()
            out.update(self.logic.counters)
            out['valves'] = ''.join(str(v) for v in self.logic.state)
            out.update(self.arming_values())
            return out

        def close(self):
            try:
                self.logic.close_all()
            finally:
                self.gpio.release()

    return ValveDriver(**node_kwargs)


def main(argv=None):
    """Run the valve_driver node; exit 1 at once when this machine has no usable GPIO."""
    from .node_cli import parse_cli
    from .spin import run_node
    argv, _ = parse_cli('valve_driver', __doc__.strip().splitlines()[0], argv)
    reason = gpio_unavailable()
    if reason:
        print(f'valve_driver: {reason}', file=sys.stderr)
        return 1
    return run_node(make_node, 'valve_driver', __doc__.strip().splitlines()[0], argv)


if __name__ == '__main__':
    sys.exit(main())
