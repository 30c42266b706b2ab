"""
The rig's four sensors as one sample: IIO codes -> SI values -> checks -> y', tau.

:class:`SensorFrontEnd` owns an IIO reader (hardware/iio.py) and per sensor
(``core.params.SENSOR_NAMES``: LVDT position, pressures P and N, load cell) the
linear calibration ``value = offset + gain * volts`` and the checks of
hardware/plausibility.py.  ``sample(t_ns)`` reads one sample and returns True when
every sensor gave a plausible value; then ``y`` (m, centred frame), ``p_p``,
``p_n`` (Pa absolute), ``force`` (N along +y, the load cell), ``velocity`` (m/s: the
position through a 2nd-order Butterworth at ``sensors.velocity_cutoff``, then a
backward difference, restarted after every withheld sample) and ``tau`` (N: the
actuator force A_P P_P - A_N P_N - (A_P - A_N) P_atm with the model's areas) hold
it, like core.plant.cylinder.Measurement.  Otherwise nothing of the sample is to be used:
``state[i]`` holds each sensor's fault code and :meth:`SensorFrontEnd.faults` the
reasons.  No ROS here; time is an argument (ns).
"""

from .iio import IIOReader
from .plausibility import ChannelCheck, FAULT_KIND, OK, OUT_OF_SPAN, STUCK, UNREADABLE
from ..core.laws.model import ActuatorModel
from ..core.laws.signals import Butterworth2, Differentiator
from ..core.params import SENSOR_NAMES
from ..core.plant.cylinder import Measurement

#: Fault name of a buffered capture that delivered no scan for sensors.scan_timeout.
NO_SCAN = 'adc_no_scan'


def open_reader(params):
    """Return the IIOReader of a SensorParams: its device, its channels in sensor order."""
    return IIOReader(params.device, [params.sensor(name)[0] for name in SENSOR_NAMES],
                     params.sysfs_root, params.dev_root, params.buffered,
                     params.buffer_length, params.trigger)


def fault_name(sensor, code):
    """Return the /diagnostics fault name of a sensor's fault code, e.g. 'position_stuck'."""
    return f'{sensor}_{FAULT_KIND[code]}'


class SensorFrontEnd:
    """Calibrated, checked samples of the rig's four sensors (module docstring)."""

    def __init__(self, params, model_rig, sample_rate, reader):
        self.reader = reader
        self.sample_rate = float(sample_rate)
        self.model = ActuatorModel(model_rig)
        n = len(SENSOR_NAMES)
        self.values = [0.0] * n
        self.state = [OK] * n
        self.no_scan = False
        self.changed = False        # a fault state changed at the last sample
        self._last_scan_ns = None
        self._restart = True
        self.y = self.p_p = self.p_n = self.force = self.velocity = self.tau = 0.0
        self.t_ns = None
        self.configure(params)

    def configure(self, params):
        """Take new calibrations, spans and windows (the channels stay the reader's)."""
        params.validate()
        self.params = params
        self._offset, self._gain, self.checks = [], [], []
        for i, name in enumerate(SENSOR_NAMES):
            _, offset, gain, lo, hi, noise = params.sensor(name)
            sigma = noise / abs(gain) / self.reader.lsb_volts[i]
            self._offset.append(offset)
            self._gain.append(gain)
            self.checks.append(ChannelCheck(lo, hi, params.stuck_window, sigma))
        self._timeout_ns = int(params.scan_timeout * 1e9)
        self._cutoff = params.velocity_cutoff
        Butterworth2(self._cutoff, self.sample_rate)      # refuse a cutoff above fs/2 now
        self._restart = True

    def step_si(self, i):
        """Return one ADC code step of sensor i in its SI unit."""
        return abs(self._gain[i]) * self.reader.lsb_volts[i]

    def sample(self, t_ns):
        """Read and check one sample at t_ns (int ns); True if it may be published."""
        self.changed = False
        reader = self.reader
        fresh = reader.read(t_ns)
        if reader.buffered and reader.stale:
            # No new scan yet (the ADC's trigger and this clock are not in phase):
            # nothing to publish, a fault only once it lasts.
            late = (self._last_scan_ns is not None
                    and t_ns - self._last_scan_ns > self._timeout_ns)
            if late != self.no_scan:
                self.no_scan = late
                self.changed = True
            self._restart = self._restart or late
            return False
        if reader.buffered:
            self._last_scan_ns = t_ns
            if self.no_scan:
                self.no_scan = False
                self.changed = True
        good = True
        values, state, checks = self.values, self.state, self.checks
        for i in range(len(values)):
            if not fresh and reader.errors[i]:
                code = checks[i].unreadable()
            else:
                v = self._offset[i] + self._gain[i] * reader.volts[i]
                values[i] = v
                code = checks[i].update(reader.raw[i], v)
            if code != state[i]:
                state[i] = code
                self.changed = True
            if code:
                good = False
        if not good:
            self._restart = True
            return False
        y = values[0]
        if self._restart:
            self._filter = Butterworth2(self._cutoff, self.sample_rate)
            self._diff = Differentiator()
            self._restart = False
        self.t_ns = t_ns
        self.y, self.p_p, self.p_n, self.force = y, values[1], values[2], values[3]
        self.velocity = self._diff(t_ns * 1e-9, self._filter(y))
        self.tau = self.model.actuator_force(self.p_p, self.p_n)
        return True

    def measurement(self):
        """Return the last good sample as a core.plant.cylinder.Measurement (t in s)."""
        return Measurement(self.t_ns * 1e-9, self.y, self.p_p, self.p_n, self.force,
                           self.tau, self.velocity)

    def faults(self):
        """Return {fault name: reason} of the sensors that are faulty now."""
        out = {}
        reader = self.reader
        for i, name in enumerate(SENSOR_NAMES):
            code = self.state[i]
            if code == UNREADABLE:
                out[fault_name(name, code)] = reader.errors[i]
            elif code == OUT_OF_SPAN:
                chk = self.checks[i]
                out[fault_name(name, code)] = (
                    f'{name} {self.values[i]:.6g} outside its span [{chk.lo:.6g}, '
                    f'{chk.hi:.6g}] (in_voltage{reader.channels[i]}: code {reader.raw[i]})')
            elif code == STUCK:
                out[fault_name(name, code)] = (
                    f'in_voltage{reader.channels[i]} read code {reader.raw[i]} for '
                    f'{self.checks[i].stuck.run} samples; expected noise '
                    f'{self.checks[i].stuck.sigma_codes:.2f} codes')
        if self.no_scan:
            out[NO_SCAN] = (f'{reader.path}: no new scan for more than '
                            f'{self.params.scan_timeout:.3f} s')
        return out

    def fault_names(self):
        """Return every fault name this front end can raise."""
        kinds = (UNREADABLE, OUT_OF_SPAN, STUCK)
        names = [fault_name(s, c) for s in SENSOR_NAMES for c in kinds]
        return names + [NO_SCAN]

    def stuck_checks(self):
        """Return {sensor: description of its stuck check} for /diagnostics."""
        return {name: chk.stuck.describe() for name, chk in zip(SENSOR_NAMES, self.checks)}
