"""
The package's plant behind a fake IIO tree and fake GPIO lines: a rig to rehearse on.

:class:`FakeRig` owns a core.loop.assembly.PlantBlock (the simulated actuator, its noise
and the scenario's disturbance) and a hardware.fake_iio.FakeIIODevice.  Each sample
``write_sample(t)`` measures the plant at t and writes the ADC codes of that
measurement into the tree through the ``sensors`` calibration (the inverse of what
sensor_driver applies: volts = (value - offset) / gain, the code nearest to them,
clipped to the ADC range); ``set_levels`` is the valve_driver's line setter
(physical levels, ``active_low`` undone); ``advance(t, t_next)`` integrates the plant
with the valves the lines hold.  The loop through it differs from the plain
simulated loop only by the ADC's quantisation (one code step of each sensor:
:meth:`FakeRig.code_steps`).  No ROS here.
"""

from .fake_iio import ADC12, ADC16, FakeIIODevice
from ..core.loop.assembly import PlantBlock
from ..core.params import SENSOR_NAMES
from ..core.safety.guard import CLOSED_VALVES

ADCS = {'ADC16': ADC16, 'ADC12': ADC12}


def adc_rounded_plant(sensors, model_rig, adc='ADC16'):
    """
    Return a plant class whose measurement is rounded as the fake rig's sensor path.

    For the offline runner (``factories={'plant_sim': cls}``): each sensor value goes
    through the same arithmetic as a fake-rig sample, SI -> the code nearest to
    (value - offset) / gain volts (fake_iio.FakeIIODevice.code_for_volts) -> volts =
    (code + ADC offset) x scale (hardware/iio.py) -> offset + gain x volts
    (hardware/sensors.py), and tau is the ``model_rig`` actuator force of the rounded
    pressures; the velocity stays the simulator's (no law reads it).  So the offline
    run of this plant is the fake rig's lockstep loop without files or ROS.
    """
    from ..core.laws.model import ActuatorModel
    from ..core.plant.cylinder import PneumaticPlant
    spec = ADCS[adc]
    lo, hi = ((-(1 << (spec['bits'] - 1)), (1 << (spec['bits'] - 1)) - 1) if spec['signed']
              else (0, (1 << spec['bits']) - 1))
    scale_v, adc_offset = float(f"{spec['scale_mv']:.9f}") * 1e-3, float(spec['offset'])
    cal = [sensors.sensor(name)[1:3] for name in SENSOR_NAMES]
    model = ActuatorModel(model_rig)

    def rounded(value, offset, gain):
        code = int(round((value - offset) / gain * 1e3 / spec['scale_mv'] - spec['offset']))
        return offset + gain * ((min(max(code, lo), hi) + adc_offset) * scale_v)

    class AdcRoundedPlant(PneumaticPlant):
        """PneumaticPlant measured through the fake rig's ADC (adc_rounded_plant)."""

        def measure(self, t=None):
            m = super().measure(t)
            y, p_p, p_n, force = (rounded(v, *c) for v, c in
                                  zip((m.y, m.p_p, m.p_n, m.force), cal))
            return m._replace(y=y, p_p=p_p, p_n=p_n, force=force,
                              tau=model.actuator_force(p_p, p_n))

    return AdcRoundedPlant


class FakeRig:
    """A simulated rig seen through a fake ADC tree and fake valve lines."""

    def __init__(self, groups, sysfs_root, seed=0, disturbance=None, adc='ADC16',
                 lines=(0, 1, 2, 3), active_low=False):
        self.block = PlantBlock(groups, seed, disturbance, arming=False)  # the driver arms
        self.sensors = groups['sensors']
        self.channels = [self.sensors.sensor(name)[0] for name in SENSOR_NAMES]
        self.device = FakeIIODevice(sysfs_root, name=self.sensors.device,
                                    channels=max(self.channels) + 1, **ADCS[adc])
        self.lines = [int(x) for x in lines]
        self.active_low = bool(active_low)
        self.valves = CLOSED_VALVES
        self.last = None

    def codes(self, meas):
        """Return {channel: code} of a Measurement through the calibration."""
        out = {}
        for ch, name, value in zip(self.channels, SENSOR_NAMES,
                                   (meas.y, meas.p_p, meas.p_n, meas.force)):
            _, offset, gain, *_ = self.sensors.sensor(name)
            out[ch] = self.device.code_for_volts((value - offset) / gain)
        return out

    def write_sample(self, t):
        """Measure the plant at t (s) and write its codes into the tree; return it."""
        m = self.last = self.block.sample(t)
        for ch, code in self.codes(m).items():
            self.device.write_raw(ch, code)
        return m

    def set_levels(self, levels):
        """Set the valves from the lines (valve_driver setter): {line: level} -> U1..U4."""
        inv = 1 if self.active_low else 0
        self.valves = tuple(int(levels.get(line, inv)) ^ inv for line in self.lines)

    def advance(self, t, t_next, f_ext=0.0):
        """Integrate the plant from t to t_next with the valves the lines hold."""
        self.block.apply(t, t_next, self.valves, f_ext)

    def code_steps(self):
        """Return {sensor: one ADC code step in its SI unit}."""
        lsb = self.device.lsb_volts()
        return {name: abs(self.sensors.sensor(name)[2]) * lsb for name in SENSOR_NAMES}

    def close(self):
        """Close the tree's FIFO (if any)."""
        self.device.close()
