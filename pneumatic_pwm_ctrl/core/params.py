"""
Parameter sets with units, ranges and sources: one table for YAML, CLI and ROS.

Every field carries metadata ``unit``, ``lo``, ``hi``, ``desc`` and ``source``
(a paper table/section, a datasheet figure, or ``ASSUMPTION: ...``).  The same
metadata produces the ROS ParameterDescriptors, the ``--help`` of the nodes, the
generated config/core_defaults.yaml and the validation errors, so there is one place
that says what a value means.  :data:`GROUPS` maps every group name to its class.

The groups: ``rig`` is the one description of the physical actuator (cylinder,
supply, valves) that the simulator, the hardware drivers and the controllers all
read; ``plant`` holds what only the simulator has (friction, noise, initial state,
environment, numerics); ``model`` holds the controllers' deliberate departures from
the rig (each field negative = the rig's value), so a model-plant mismatch study is
one line of YAML.  The rest belong to one law, block or node each.
"""

from dataclasses import dataclass, field, fields, make_dataclass, replace
import math

from .experiments.references import DEFAULT_INTERPOLATION, INTERPOLATIONS


class ParameterError(ValueError):
    """A parameter is unknown, out of range or inconsistent with the others."""


def spec(default, unit, lo, hi, desc, source='', read_only=False, live=True,
         choices=None, inherit=False):
    """
    Declare a parameter field with its unit, closed range [lo, hi] and source.

    ``read_only``: fixed for the whole run (ROS read-only, also at start-up it is only
    set from files).  ``live=False``: set at start-up, refused while running (geometry,
    filter designs, initial state).  ``choices``: the allowed strings of a str field.
    A tuple default makes a list-of-numbers parameter, each element in [lo, hi].
    ``inherit``: a negative value means "derived" (the field says from what).
    """
    return field(default=default, metadata={
        'unit': unit, 'lo': lo, 'hi': hi, 'desc': desc, 'source': source,
        'read_only': read_only, 'live': live and not read_only,
        'choices': tuple(choices) if choices else None, 'inherit': inherit})


def _check_number(group, name, v, m):
    if not math.isfinite(v):
        raise ParameterError(f'{group}.{name} = {v!r} is not finite')
    if m['inherit'] and v < 0:
        return
    if not (m['lo'] <= v <= m['hi']):
        raise ParameterError(
            f"{group}.{name} = {v!r} {m['unit']} is outside "
            f"[{m['lo']}, {m['hi']}] ({m['desc']})")


def _coerce(group, name, default, v):
    """Return v converted to the type of ``default`` or raise ParameterError."""
    if isinstance(default, bool):
        if not isinstance(v, bool):
            raise ParameterError(f'{group}.{name} must be true or false, got {v!r}')
        return v
    if isinstance(default, tuple):
        if isinstance(v, (str, bytes)) or not hasattr(v, '__iter__'):
            raise ParameterError(f'{group}.{name} must be a list of numbers, got {v!r}')
        return tuple(_coerce(group, name, 0.0, x) for x in v)
    if isinstance(default, (int, float)):
        if isinstance(v, str) and isinstance(default, float):
            try:    # YAML 1.1 reads 2e-06 (no dot) as a string
                v = float(v)
            except ValueError:
                pass
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ParameterError(f'{group}.{name} must be a number, got {v!r}')
        if isinstance(default, int):
            if not float(v).is_integer():
                raise ParameterError(f'{group}.{name} must be an integer, got {v!r}')
            return int(v)
        return float(v)
    if isinstance(default, str) and not isinstance(v, str):
        raise ParameterError(f'{group}.{name} must be a string, got {v!r}')
    return v


class ParamSet:
    """Mixin: validation, dict round trip and dotted-name access for dataclasses."""

    group = ''

    def validate(self):
        """Raise ParameterError naming the first out-of-range or non-finite field."""
        for f in fields(self):
            v = getattr(self, f.name)
            m = f.metadata
            if isinstance(v, bool):
                continue
            if isinstance(v, str):
                if m['choices'] and v not in m['choices']:
                    raise ParameterError(f'{self.group}.{f.name} = {v!r}: use one of '
                                         f'{", ".join(m["choices"])}')
                continue
            if isinstance(v, tuple):
                if not v:
                    raise ParameterError(f'{self.group}.{f.name} must not be empty')
                for x in v:
                    _check_number(self.group, f.name, x, m)
                continue
            if isinstance(v, (int, float)):
                _check_number(self.group, f.name, v, m)
        self.check_consistency()
        return self

    def check_consistency(self) -> None:
        """Cross-field checks; subclasses override."""

    def to_dict(self):
        """Plain dict of the values (YAML and ROS parameter shape; tuples as lists)."""
        return {f.name: list(v) if isinstance(v, tuple) else v
                for f in fields(self) for v in (getattr(self, f.name),)}

    @classmethod
    def from_dict(cls, values, base=None):
        """Build from a dict, starting at ``base`` (or the defaults); validate."""
        obj = base if base is not None else cls()
        names = {f.name: f for f in fields(cls)}
        if values is not None and not isinstance(values, dict):
            raise ParameterError(f'group {cls.group!r} must be a mapping, got {values!r}')
        updates = {}
        for key, v in (values or {}).items():
            if key not in names:
                raise ParameterError(
                    f'unknown parameter {cls.group}.{key}; known: {", ".join(sorted(names))}')
            updates[key] = _coerce(cls.group, key, names[key].default, v)
        return replace(obj, **updates).validate()

    def with_changes(self, **values):
        """Return a validated copy with ``values`` changed."""
        return type(self).from_dict(values, base=self)

    @classmethod
    def describe(cls):
        """Yield (name, default, unit, lo, hi, desc, source, read_only) per field."""
        for f in fields(cls):
            m = f.metadata
            yield (f.name, f.default, m['unit'], m['lo'], m['hi'], m['desc'],
                   m['source'], m['read_only'])

    @classmethod
    def metadata(cls, name):
        """Return the metadata dict of field ``name``."""
        return next(f.metadata for f in fields(cls) if f.name == name)

    @classmethod
    def live_fields(cls):
        """Return the names of the fields a running node may change."""
        return tuple(f.name for f in fields(cls) if f.metadata['live'])


INF = float('inf')
_VALVE_SOURCE = ('ASSUMPTION: datasheet ~180 Nl/min -> C 4.3e-9..7.1e-9 (MODEL.md s.2); '
                 'identify on the rig (pneumatic_identify)')


@dataclass(frozen=True)
class RigParams(ParamSet):
    """
    The physical actuator: cylinder, supply and valves (MODEL.md section 2, Table V).

    One description read by the simulator (plant_sim), the hardware drivers and, through
    ``model`` overrides, the controllers.  Defaults stand for the paper's bench.
    """

    group = 'rig'
    stroke: float = spec(0.1, 'm', 1e-3, 2.0, 'stroke l; y in [-l/2, l/2]', 'Table V',
                         live=False)
    mass: float = spec(0.9, 'kg', 1e-3, 100.0, 'moving mass M (piston, rod, carriage)',
                       'Table V / Sec. V-A', live=False)
    area_p: float = spec(1.814e-4, 'm^2', 1e-7, 1e-1, 'piston area A_P of chamber P', 'Table V',
                         live=False)
    area_n: float = spec(1.814e-4, 'm^2', 1e-7, 1e-1, 'piston area A_N of chamber N', 'Table V',
                         live=False)
    viscous: float = spec(50.0, 'N s/m', 0.0, 1e5, 'viscous friction b_v', 'Table V')
    polytropic: float = spec(1.2, '', 1.0, 1.4, 'polytropic constant k', 'Table V')
    temperature: float = spec(296.0, 'K', 200.0, 400.0, 'supply temperature T', 'Table V')
    gas_constant: float = spec(287.0, 'J/(kg K)', 280.0, 300.0, 'gas constant r of air',
                               'physics')
    supply_pressure: float = spec(3e5, 'Pa', 1e4, 2e6, 'supply pressure P_S (absolute)',
                                  'Table V')
    exhaust_pressure: float = spec(1e5, 'Pa', 1e3, 2e6, 'exhaust pressure P_E (absolute)',
                                   'Table V')
    atmospheric_pressure: float = spec(1.01325e5, 'Pa', 1e3, 2e6,
                                       'ambient pressure acting on the rod area A_P - A_N',
                                       'standard atmosphere')
    dead_volume_p: float = spec(2e-6, 'm^3', 1e-9, 1e-2, 'dead volume V0P of chamber P',
                                'ASSUMPTION: 1-3 cm^3 of ports and tubing (MODEL.md s.2)',
                                live=False)
    dead_volume_n: float = spec(2e-6, 'm^3', 1e-9, 1e-2, 'dead volume V0N of chamber N',
                                'ASSUMPTION: 1-3 cm^3 of ports and tubing (MODEL.md s.2)',
                                live=False)
    conductance_1: float = spec(5e-9, 'm^3/(s Pa)', 0.0, 1e-6,
                                'ISO 6358 sonic conductance C of valve U1 (supply->P; b2)',
                                _VALVE_SOURCE)
    conductance_2: float = spec(5e-9, 'm^3/(s Pa)', 0.0, 1e-6,
                                'sonic conductance C of valve U2 (P->exhaust; b3)', _VALVE_SOURCE)
    conductance_3: float = spec(5e-9, 'm^3/(s Pa)', 0.0, 1e-6,
                                'sonic conductance C of valve U3 (supply->N; b5)', _VALVE_SOURCE)
    conductance_4: float = spec(5e-9, 'm^3/(s Pa)', 0.0, 1e-6,
                                'sonic conductance C of valve U4 (N->exhaust; b4)', _VALVE_SOURCE)
    critical_ratio: float = spec(0.35, '', 0.05, 0.95, 'ISO 6358 critical pressure ratio b',
                                 'ASSUMPTION: typical for small solenoid valves; identify')
    laminar_ratio: float = spec(0.999, '', 0.9, 0.99999,
                                'pressure ratio above which the flow is laminar (linear)',
                                'ISO 6358-2')
    opening_delay: float = spec(1.3e-3, 's', 0.0, 0.1,
                                'delay from a rising command to the valve opening',
                                'Sec. V-A: Matrix GNK821213C3K, 1.3 ms')
    closing_delay: float = spec(0.2e-3, 's', 0.0, 0.1,
                                'delay from a falling command to the valve closing',
                                'Sec. V-A: Matrix GNK821213C3K, 0.2 ms')

    def check_consistency(self) -> None:
        """Supply above exhaust."""
        if self.supply_pressure <= self.exhaust_pressure:
            raise ParameterError(
                f'{self.group}.supply_pressure ({self.supply_pressure} Pa) must be above '
                f'{self.group}.exhaust_pressure ({self.exhaust_pressure} Pa)')

    @property
    def conductances(self) -> tuple:
        """Return (C1, C2, C3, C4) of valves U1..U4."""
        return (self.conductance_1, self.conductance_2, self.conductance_3,
                self.conductance_4)


@dataclass(frozen=True)
class PlantParams(ParamSet):
    """
    What only the simulated rig has (MODEL.md section 2): effects no law models.

    Friction, valve conductance ramp, load and environment, sensor noise, the initial
    state and the integrator.  The actuator itself is the ``rig`` group.
    """

    group = 'plant'
    load_mass: float = spec(0.0, 'kg', 0.0, 100.0,
                            'mass hung on the pulley (E6): adds inertia and a weight '
                            'force load_mass*g along +y', 'Sec. V-B.5, Fig. 13', live=False)
    conductance_ramp: float = spec(0.0, 's', 0.0, 0.01,
                                   'time the conductance takes from 0 to C (and back) '
                                   'after a delay; 0: it switches at once',
                                   'ASSUMPTION: 0 (MODEL.md s.2: the ramp is optional and '
                                   'the paper gives no spool travel time); identify')
    coulomb_friction: float = spec(1.0, 'N', 0.0, 1e4,
                                   'dry (Coulomb) friction of the guide rail F_c',
                                   'ASSUMPTION: Sec. V-B cites non-repeatable guide-rail '
                                   'dry friction, size not given; ~3 % of max force')
    static_friction: float = spec(1.5, 'N', 0.0, 1e4, 'breakaway (stiction) force F_s >= F_c',
                                  'ASSUMPTION: as coulomb_friction')
    stribeck_velocity: float = spec(5e-3, 'm/s', 1e-5, 1.0,
                                    'velocity scale of the stiction-to-Coulomb decay',
                                    'ASSUMPTION: typical of pneumatic cylinders')
    friction_smoothing: float = spec(1e-3, 'm/s', 1e-6, 1.0,
                                     'tanh regularisation velocity of the dry friction',
                                     'numerics: smooth sign for a fixed-step integrator')
    initial_position: float = spec(0.0, 'm', -1.0, 1.0, 'initial piston position y(0)',
                                   'scenario', live=False)
    initial_pressure_p: float = spec(-1.0, 'Pa', 1e3, 2e6,
                                     'initial P_P; negative: (rig.supply_pressure + '
                                     'rig.exhaust_pressure) / 2',
                                     'ASSUMPTION: half way between P_E and P_S (2 bar on the '
                                     "paper's rig)", live=False, inherit=True)
    initial_pressure_n: float = spec(-1.0, 'Pa', 1e3, 2e6,
                                     'initial P_N; negative: (rig.supply_pressure + '
                                     'rig.exhaust_pressure) / 2',
                                     'ASSUMPTION: half way between P_E and P_S (2 bar on the '
                                     "paper's rig)", live=False, inherit=True)
    wall_enabled: bool = spec(False, '', 0, 1, 'soft environment wall on the +y side', 'E7')
    wall_position: float = spec(0.0145, 'm', -1.0, 1.0,
                                'wall surface position (slave contact starts here)',
                                'Sec. V-C: soft material 14.5 mm from the slave zero')
    wall_stiffness: float = spec(2000.0, 'N/m', 0.0, 1e7, 'environment stiffness k_e',
                                 'ASSUMPTION: soft foam, 10 N at 5 mm')
    wall_damping: float = spec(20.0, 'N s/m', 0.0, 1e5, 'environment damping b_e',
                               'ASSUMPTION')
    position_noise: float = spec(2e-5, 'm', 0.0, 1e-2, 'LVDT noise standard deviation',
                                 'ASSUMPTION: 20 um, 16-bit ADC (DS1104) on a +-50 mm LVDT '
                                 'with analogue noise')
    pressure_noise: float = spec(300.0, 'Pa', 0.0, 1e5, 'pressure sensor noise std',
                                 'ASSUMPTION: 0.1 % of a 0-3 bar gauge span')
    force_noise: float = spec(0.05, 'N', 0.0, 100.0, 'load cell noise std',
                              'ASSUMPTION: ELPF load cell, few mV/V with amplifier noise')
    integration_step: float = spec(5e-5, 's', 1e-7, 1e-3,
                                   'maximal RK4 step between valve edges',
                                   'convergence study in bench/convergence.py', live=False)
    coupled_mass: float = spec(0.0, 'kg', 0.0, 100.0,
                               'mass moving rigidly with the piston on the far side of the '
                               "load cell (the operator's hand gripping the master handle): "
                               "adds inertia, and the load cell reads f_ext - coupled_mass y''",
                               'physics (Table XI: the master load cell measures tau_h); E7 '
                               'sets it on the master to the hand mass of van Beek et al. '
                               '2015 (Sci. Rep. 5:18004, Fig. 3: M 0.554 kg; ASSUMPTION, range '
                               '0.2-1.5 kg swept in docs/teleop_master.md)', live=False)

    def check_consistency(self) -> None:
        """Stiction not below Coulomb friction."""
        if self.static_friction < self.coulomb_friction:
            raise ParameterError('plant.static_friction must be >= plant.coulomb_friction')


def _overrides_of(cls, group, doc):
    """
    Return a ParamSet class with ``cls``'s fields, each defaulting to -1 = inherit.

    A negative value means "the value of ``cls``'s group"; any other value must lie in
    the field's range.  :meth:`resolve` applies the overrides to an instance of ``cls``.
    """
    specs = []
    for f in fields(cls):
        m = dict(f.metadata)
        m.update(inherit=True, desc=f"{m['desc']}; negative: the {cls.group}'s value",
                 source=f'override of {cls.group}.{f.name}')
        specs.append((f.name, float, field(default=-1.0, metadata=m)))

    def resolve(self, base: 'RigParams') -> 'RigParams':
        """Return ``base`` with every non-negative field of these overrides applied."""
        changes = {k: v for k, v in self.to_dict().items() if v >= 0.0}
        try:
            return replace(base, **changes).validate() if changes else base
        except ParameterError as exc:
            raise ParameterError(f'{group} overrides: {exc}') from None

    def overridden(self) -> dict:
        """Return {name: value} of the fields that depart from the base."""
        return {k: v for k, v in self.to_dict().items() if v >= 0.0}

    new = make_dataclass(f'{group.capitalize()}Params', specs, bases=(ParamSet,),
                         frozen=True, namespace={'group': group, '__doc__': doc,
                                                 'resolve': resolve,
                                                 'overridden': overridden})
    new.__module__ = __name__
    return new


ModelParams = _overrides_of(RigParams, 'model', """
    The controllers' own model of the actuator (MODEL.md section 3): the rig with overrides.

    Every field defaults to -1, the rig's value; a value >= 0 is a deliberate departure
    (Table X runs model mass 1.4 kg on real 0.9 to 1.9 kg: ``model: {mass: 1.4}``), so
    a controller on a cylinder that ``rig`` describes needs no ``model`` field at all.
    Each b_i uses the conductance of its own valve: b2 U1 (supply->P), b3 U2 (P->exhaust),
    b4 U4 (N->exhaust), b5 U3 (supply->N).  The valve delays are what the scheduler's
    delay compensation assumes.  The soft limits follow ``rig.stroke``, never
    ``model.stroke`` (a controller names a difference at start-up).
    """)


@dataclass(frozen=True)
class SamplingParams(ParamSet):
    """The loop's sample clock (MODEL.md s.5, s.12): one value every node reads."""

    group = 'sampling'
    period: float = spec(0.002, 's', 1e-4, 0.1, 'control sample period T_s = PWM slot length',
                         'Sec. V-A: 500 Hz', read_only=True)

    @property
    def rate(self) -> float:
        """Return the sample rate 1/T_s (Hz)."""
        return 1.0 / self.period


@dataclass(frozen=True)
class EstimatorParams(ParamSet):
    """How y' and y'' reach the laws from the sensors (MODEL.md s.10)."""

    group = 'estimator'
    velocity_cutoff: float = spec(60.0, 'Hz', 1.0, 240.0,
                                  'Butterworth cutoff of the differentiated position',
                                  "measured with differentiated y'' (bench/estimator_scan."
                                  'py, seeds 0-2): 40 Hz lags (E1 overshoot and rest p-p '
                                  'x1.7), 70-120 Hz pass more LVDT noise (MBC7 TNSS x1.6-2.7); '
                                  '60 Hz (6x the 10 Hz loop bandwidth) is best', live=False)
    acceleration_source: str = spec('differentiation', '', 0, 0,
                                    "'differentiation' (second difference of the filtered "
                                    "position) or 'force_balance' (pressures and load cell)",
                                    "Sec. V-A (the paper's stated processing is numerical "
                                    'differentiation); MODEL.md s.10. Measured (docs/'
                                    'reproduction.md, ablation accel_force_balance): the '
                                    'force balance is 7x less noisy but misses loads the '
                                    'load cell does not see (E6 pulley weight: 5 mm offset) '
                                    "and switches 6-7x less than the paper's rig; "
                                    'differentiation switches within 2.5x of it (E1 MBC3 '
                                    '115 / MBC7 43 Hz vs 46 / 38) and all 16 comparisons hold',
                                    live=False, choices=('differentiation', 'force_balance'))
    acceleration_cutoff: float = spec(0.0, 'Hz', 0.0, 240.0,
                                      'Butterworth cutoff of the acceleration estimate; 0 = '
                                      'unfiltered (the 60 Hz position filter already limits '
                                      "the differentiated y'' noise)",
                                      'measured (bench/estimator_scan.py, differentiation, '
                                      "seeds 0-2): any y'' filter adds lag; 40-60 Hz raise "
                                      'E1 TNSS 2-4x and overshoot 3-4x, 120-240 Hz gain '
                                      'nothing over none', live=False)


@dataclass(frozen=True)
class MBCParams(ParamSet):
    """Model-based sliding-mode position controller, eqs. (11)-(18) corrected."""

    group = 'mbc'
    omega: float = spec(60.0, 'rad/s', 1.0, 1000.0, 'surface bandwidth w_p, eq. (11)',
                        'Sec. V-B')
    alpha: float = spec(0.1, '', 0.0, 10.0, 'bound on the relative error of f, eq. (16)',
                        'Sec. V-B')
    beta_gm: float = spec(1.1, '', 1.0, 10.0, 'gain margin on b, eq. (16)', 'Sec. V-B')
    eta: float = spec(100.0, 'm/s^3', 0.0, 1e6, 'reaching rate eta_p, eq. (18)', 'Sec. V-B')
    boundary_layer: float = spec(0.0, 'm/s^2', 0.0, 1e6,
                                 'phi of sat(s/phi) in place of sgn(s); 0 gives sgn',
                                 'option (MODEL.md s.6)')
    anti_windup: bool = spec(False, '', 0, 1,
                             'freeze the integral of e while u is saturated against it',
                             'option (MODEL.md s.6); off in the paper')
    profile_rule: str = spec('max_b', '', 0, 0,
                             "7-mode profile: automatic 'max_b' (larger b_i) or 'E1' "
                             "(eq. B4), or fixed 'pressurising' / 'venting'",
                             'Sec. IV end / App. A',
                             choices=('max_b', 'E1', 'pressurising', 'venting'))
    profile_dwell: float = spec(0.01, 's', 0.0, 10.0,
                                'minimum time between profile changes',
                                'ASSUMPTION: one PWM period ("periodically", Sec. IV)')


@dataclass(frozen=True)
class StiffnessParams(ParamSet):
    """9-mode stiffness holding (core/laws/stiffness.py; beyond the paper, its Sec. VI)."""

    group = 'stiffness'
    pressure_sum: float = spec(4e5, 'Pa', 1e4, 4e6,
                               'set point of P_P + P_N (sets the pneumatic stiffness)',
                               'default P_S + P_E: where the 7-mode loop sits (E1 = 0)')
    bandwidth: float = spec(100.0, '1/s', 0.0, 1e4,
                            'rate lambda of the pressure-sum correction',
                            'ASSUMPTION: scanned 20/50/100 on E5, 100 holds the sum best')
    hysteresis: float = spec(0.2, '', 0.0, 10.0,
                             'relative cost margin before the map leaves its last mode pair',
                             'ASSUMPTION: limits pair chatter')


@dataclass(frozen=True)
class SCParams(ParamSet):
    """Switched baselines SC3/SC7 (MODEL.md s.7, ref. [30])."""

    group = 'sc'
    omega: float = spec(60.0, 'rad/s', 1.0, 1000.0, 'surface bandwidth lambda',
                        'ASSUMPTION: the MBC value')
    integral: bool = spec(False, '', 0, 1,
                          'true: the MBC surface (d/dt + w)^3 int(e) of eq. (11); false: '
                          's = e" + 2 w e\' + w^2 e (ref. [30] style, no windup)',
                          'ASSUMPTION: [30] is not given; the integral surface winds up '
                          'under bang-bang control (30 mm overshoot on E1)', live=False)
    epsilon: float = spec(0.5, 'm/s^2', 0.0, 1e6, 'inner threshold eps (M1 band)',
                          'tuned once on E1 (bench/reproduce_tune_sc.py -> '
                          'config/sc_thresholds.yaml, rule in analysis/sctune.py): E1 RMS '
                          'within 3.2 % of MBC (the spread of Table VI), rest bounded as the '
                          "closed-loop test bounds every law (Table VII's largest x2 / x3 / "
                          'x1.5; a limit cycle allowed), then the closest RMS')
    beta: float = spec(50.0, 'm/s^2', 0.0, 1e6, 'outer threshold beta (full modes)',
                       'tuned with epsilon (same rule, config/sc_thresholds.yaml)')
    dwell: float = spec(0.04, 's', 0.0, 10.0, 'minimum time between vent/pressurise choices',
                        'App. A (40 ms)')

    def check_consistency(self) -> None:
        """Check eps <= beta."""
        if self.epsilon > self.beta:
            raise ParameterError('sc.epsilon must not exceed sc.beta')


@dataclass(frozen=True)
class ForceParams(ParamSet):
    """Master force switching law (App. A, eq. (B1) corrected, Table XII)."""

    group = 'force'
    omega: float = spec(50.0, 'rad/s', 1.0, 1000.0, 'w_f of eq. (B1)', 'Sec. V-C')
    xi: float = spec(1.0, '', 0.0, 10.0, 'damping xi of eq. (B1)', 'Sec. V-C')
    epsilon: float = spec(0.5, 'N', 0.0, 1e4,
                          'inner threshold eps (band_rule force_step: its floor)', 'Sec. V-C')
    beta: float = spec(1.7, 'N', 0.0, 1e4,
                       'outer threshold beta (band_rule force_step: its floor)', 'Sec. V-C')
    dwell: float = spec(0.04, 's', 0.0, 10.0, 'minimum time between vent/pressurise choices',
                        'Sec. V-C (tau = 40 ms)')
    filter_cutoff: float = spec(10.0, 'Hz', 0.5, 240.0,
                                'Butterworth (2nd order) cutoff on the force error',
                                'Sec. V-A', live=False)
    force_source: str = spec('load_cell', '', 0, 0,
                             "controlled force: 'load_cell' (-F_load, the hand interaction "
                             "force, e_f = -tau_h - tau_e) or 'pressures' (actuator force)",
                             'Sec. V-C; MODEL.md s.8-9', live=False,
                             choices=('load_cell', 'pressures'))
    band_rule: str = spec('force_step', '', 0, 0,
                          "'force_step': the M1 and half-mode bands sized every sample from "
                          'the model so that one sample of the smallest action lands inside '
                          "them (epsilon and beta the floors; core/laws/force.py); 'fixed': "
                          "epsilon and beta as given (the paper's law)",
                          "App. A, (B3) tau' = M b_i: one 0.9 ms pulse moves tau by 1.7-4 N, "
                          "more than the paper's 0.5 / 1.7 N bands, which then limit-cycle "
                          '(docs/teleop_master.md)', choices=('force_step', 'fixed'))
    band_margin: float = spec(1.0, '', 0.0, 10.0,
                              'band_rule force_step: scale of the sized bands (1: one '
                              'sample of the smallest action just lands inside; below 1 '
                              'the relay dithers, above 1 it holds longer)',
                              'the rule itself (core/laws/force.py); trade-off measured in '
                              'docs/teleop_master.md')

    def check_consistency(self) -> None:
        """Check eps <= beta."""
        if self.epsilon > self.beta:
            raise ParameterError('force.epsilon must not exceed force.beta')


@dataclass(frozen=True)
class PwmParams(ParamSet):
    """PWM scheduling (MODEL.md s.5)."""

    group = 'pwm'
    period_slots: int = spec(5, 'slots', 1, 1000, 'slots per PWM period (10 ms / 2 ms)',
                             'Sec. V-A', read_only=True)
    carry_error: bool = spec(False, '', 0, 1,
                             "carry each period's duty rounding error into the next "
                             '(first-order sigma-delta)', 'beyond the paper; off = paper',
                             live=False)
    delay_compensation: bool = spec(False, '', 0, 1,
                                    'choose pulse widths by the open time the delayed valves '
                                    'deliver (lengthen by t_open - t_close, drop unopenable)',
                                    'beyond the paper; off = paper', live=False)


@dataclass(frozen=True)
class OperatorParams(ParamSet):
    """
    Simulated hand on the master (MODEL.md s.9): impedance toward an intent.

    F_h = k_h (x_i - y_m) + b_h (x_i' - y_m').  The hand's mass m_h grips the handle
    and moves with the master beyond its load cell: it is the master plant's
    ``plant.coupled_mass`` (E7 sets it), not a field here.
    """

    group = 'operator'
    stiffness: float = spec(135.0, 'N/m', 0.0, 1e5, 'hand stiffness k_h',
                            'van Beek et al. 2015 (Sci. Rep. 5:18004, Fig. 3: arm holding a '
                            'haptic handle, mass-damper-spring fit: K 135 N/m); ASSUMPTION '
                            'that it holds here, range 100-1000 N/m swept in '
                            'docs/teleop_master.md')
    damping: float = spec(6.5, 'N s/m', 0.0, 1e4, 'hand damping b_h',
                          'van Beek et al. 2015 (as stiffness: B 6.45 N s/m); ASSUMPTION, '
                          'range 3-30 N s/m swept in docs/teleop_master.md')
    amplitude: float = spec(0.014, 'm', 0.0, 0.05, 'free-motion intent amplitude '
                            '(RMS about 10 mm)', 'Sec. V-C')
    frequency: float = spec(0.75, 'Hz', 0.01, 10.0, 'free-motion frequency (3 cycles)',
                            'ASSUMPTION: 3 cycles in 4 s')
    push_depth: float = spec(0.03, 'm', -0.05, 0.1, 'intent position of the contact push',
                             'ASSUMPTION: 15 mm past the wall')
    push_duration: float = spec(2.0, 's', 0.0, 10.0, 'length of the contact push',
                                'Sec. V-C: about 2 s', live=False)
    repeats: int = spec(3, '', 1, 100, 'pattern repeats over the run', 'Sec. V-C',
                        live=False)


@dataclass(frozen=True)
class SafetyParams(ParamSet):
    """
    Watchdogs, input checks and soft position limits of the nodes (MODEL.md s.11).

    The timeouts act in realtime (wall time is what a valve sees); in lockstep
    nothing advances without its inputs.  Plausibility bounds reject sensor values
    no rig can produce before they reach a law's filters.
    """

    group = 'safety'
    sensor_timeout: float = spec(0.05, 's', 1e-3, 10.0,
                                 'controller: no complete, fresh sensor sample for this long '
                                 '-> duty M1 (all valves closed), ERROR',
                                 'ASSUMPTION: 25 samples at 500 Hz, above the realtime '
                                 'graph latency tail (p99 about 6 ms)')
    duty_timeout: float = spec(0.05, 's', 1e-3, 10.0,
                               'pwm_scheduler: no duty_cycle for this long -> valve_command '
                               '0000 repeated, ERROR', 'ASSUMPTION: as sensor_timeout')
    valve_timeout: float = spec(0.05, 's', 1e-3, 10.0,
                                'plant_sim: no valve_command for this long -> valves 0000, '
                                'ERROR', 'ASSUMPTION: as the valve_driver watchdog_timeout')
    reference_timeout: float = spec(0.05, 's', 1e-3, 10.0,
                                    'realtime controller: a reference older than this '
                                    '(the link or its source silent) -> the law holds the '
                                    'measured position (position) or zero force (master), '
                                    'fault reference_hold, ERROR',
                                    'ASSUMPTION: as sensor_timeout (25 samples at 500 Hz)')
    reference_hold: float = spec(0.5, 's', 0.0, 60.0,
                                 'realtime controller: after this long in reference_hold '
                                 '-> duty M1 (all valves closed), fault no_reference, until '
                                 'a fresh reference arrives',
                                 'ASSUMPTION: long enough to ride out a link hiccup, short '
                                 'enough that a dead master leaves the slave sealed')
    max_input_age: float = spec(0.05, 's', 1e-3, 10.0,
                                'realtime: a header stamp older than the receiving clock by '
                                'more than this is stale and rejected',
                                'ASSUMPTION: as sensor_timeout', live=False)
    max_input_lead: float = spec(0.01, 's', 0.0, 10.0,
                                 'realtime: a header stamp ahead of the receiving clock by '
                                 'more than this is rejected (one host, one clock)',
                                 'ASSUMPTION: 5 samples', live=False)
    soft_limit_margin: float = spec(0.004, 'm', 0.0, 1.0,
                                    'soft position limits at +-(rig.stroke/2 - margin): '
                                    'beyond them the controller enters its safe state '
                                    '(soft_limit_recovery)',
                                    'ASSUMPTION: 4 mm before the end stops; the largest |y| '
                                    'of the offline E1-E7 runs is 35.3 mm (E3, SC3; '
                                    'bench/soft_limit_margin.py)')
    soft_limit_hysteresis: float = spec(0.002, 'm', 0.0, 0.1,
                                        'return: the safe state ends once the piston is '
                                        'this far back inside the window',
                                        'ASSUMPTION: 100x the 0.02 mm position noise')
    soft_limit_recovery: str = spec('auto', '', 0, 0,
                                    "after a soft-limit trip: 'hold' (duty M1 until "
                                    "~/clear_fault), 'return' (a bounded return drive "
                                    'back inside the window, then the law resumes) or '
                                    "'auto' (return when the plant is simulated, "
                                    'simulated_plant: the offline runner and the '
                                    'pneumatic_graph loops; hold otherwise, i.e. on hardware)',
                                    'issue 13: simulated, a trip is a real excursion and M1 '
                                    'alone left the piston outside for the rest of the run; '
                                    'on a rig a trip may be a sensor fault: a person decides',
                                    choices=('auto', 'hold', 'return'))
    return_speed: float = spec(0.02, 'm/s', 1e-4, 1.0,
                               'return: speed of the ramp the return drive tracks back into '
                               'the window',
                               'ASSUMPTION: 1/10 of the 0.2 m/s of an E1 step; the 6 mm from '
                               'an end stop to the clear line take 0.3 s')
    return_duty: float = spec(0.4, '', 0.2, 1.0,
                              'return: duty of the half mode (M2..M5) while the return '
                              'drive pushes (the rest of each period is M1); at least one '
                              'slot of pwm.period_slots',
                              'ASSUMPTION: 2 of the 5 slots of a PWM period')
    max_pressure: float = spec(1.2e6, 'Pa', 1e4, 1e8,
                               'largest plausible chamber pressure (absolute); above it '
                               'pressure_p/n is rejected',
                               'ASSUMPTION: 2x the 0.6 MPa rating of standard cylinders',
                               live=False)
    max_speed: float = spec(5.0, 'm/s', 1e-3, 1e3,
                            'largest plausible piston speed; joint_states beyond is rejected',
                            'ASSUMPTION: 3x the 1.5 m/s rating of small cylinders', live=False)
    max_force: float = spec(2000.0, 'N', 1.0, 1e6,
                            'largest plausible load-cell / external / reference force',
                            'ASSUMPTION: about 10x the 180 N a 600 kPa gauge 15 mm bore '
                            'cylinder gives', live=False)
    position_slack: float = spec(0.01, 'm', 0.0, 1.0,
                                 'joint_states positions more than this outside '
                                 '+-rig.stroke/2 are rejected as implausible',
                                 'ASSUMPTION: sensor span beyond the stroke', live=False)
    restart_settle: float = spec(0.3, 's', 0.0, 10.0,
                                 'lockstep: after a (re)start a controller answers only the '
                                 'newest complete sample once its inputs were quiet this long '
                                 '(TRANSIENT_LOCAL history replays up to 1000 samples)',
                                 'ASSUMPTION: history arrives in one burst of < 0.1 s', live=False)


@dataclass(frozen=True)
class ReferenceParams(ParamSet):
    """The position reference y_d(t) (core/experiments/references.py), the fields of its kind."""

    group = 'reference'
    kind: str = spec('steps', '', 0, 0, 'steps | sine | sawtooth | file', 'EXPERIMENTS.md',
                     choices=('steps', 'sine', 'sawtooth', 'file'))
    levels: tuple = spec((0.02, -0.02), 'm', -1.0, 1.0, 'steps: levels, cycled', 'E1')
    hold: float = spec(2.0, 's', 1e-3, 1e6, 'steps: hold time per level',
                       'ASSUMPTION (E1: 2 s)')
    amplitude: float = spec(0.02, 'm', 0.0, 1.0, 'sine: amplitude', 'eq. (31): 20 mm')
    frequency: float = spec(1.0, 'Hz', 0.0, 100.0, 'sine: frequency', 'Sec. V-B.4: 0.1-3 Hz')
    offset: float = spec(0.0, 'm', -1.0, 1.0, 'sine: offset', 'eq. (31)')
    low: float = spec(-0.035, 'm', -1.0, 1.0, 'sawtooth: low end', 'Fig. 8')
    high: float = spec(0.035, 'm', -1.0, 1.0, 'sawtooth: high end', 'Fig. 8')
    period: float = spec(4.0, 's', 1e-3, 1e6, 'sawtooth: period', 'ASSUMPTION (Fig. 8)')
    path: str = spec('', '', 0, 0, "file: CSV of 't,y' rows (s, m); relative to the scenario "
                     'file that names it', 'user')
    interpolation: str = spec(DEFAULT_INTERPOLATION, '', 0, 0,
                              "file: y_d' to y_d''' per continuous segment from 'auto' "
                              "(the quintic where it stays within 5 % of the rows' range, "
                              "else 'pchip'), 'pchip' (shape-preserving: never leaves the "
                              "rows' range), 'quintic' (C4 spline), 'cubic', or 'linear' "
                              '(slopes only); a spline that rings is refused',
                              'issue 21: a 0.5 ms ramp between steps made the quintic '
                              'reach 17 m; bench/file_reference_methods.py',
                              choices=INTERPOLATIONS)

    #: The fields each kind reads (the others are ignored).
    KIND_FIELDS = {'steps': ('levels', 'hold'), 'sine': ('amplitude', 'frequency', 'offset'),
                   'sawtooth': ('low', 'high', 'period'), 'file': ('path', 'interpolation')}

    def check_consistency(self) -> None:
        """Check that a file reference names its file."""
        if self.kind == 'file' and not self.path:
            raise ParameterError('reference.path must name a CSV file for kind file')

    def spec_dict(self) -> dict:
        """Return the make_reference dict of this kind: {'kind': ..., its fields}."""
        out: dict = {'kind': self.kind}
        for key in self.KIND_FIELDS[self.kind]:
            v = getattr(self, key)
            out[key] = list(v) if isinstance(v, tuple) else v
        return out


@dataclass(frozen=True)
class TeleopParams(ParamSet):
    """The force-position coupling of the pair (core/teleop/link.py TeleopLink, MODEL.md s.9)."""

    group = 'teleop'
    derivative_cutoff: float = spec(20.0, 'Hz', 0.5, 240.0,
                                    'Butterworth cutoff before differentiating the master '
                                    "position into the slave's y_d', y_d''",
                                    'ASSUMPTION: 2x the operator band (< 10 Hz)', live=False)
    delay: float = spec(0.0, 's', 0.0, 2.0, 'one-way delay of each direction of the '
                        'master-slave link, in whole samples (core/teleop/channel.py)',
                        "Sec. V-C: the paper's pair shares one site (no delay)", live=False)
    jitter: float = spec(0.0, 's', 0.0, 1.0, 'extra delay per message, uniform in [0, '
                         'jitter], whole samples; the order is kept', 'ASSUMPTION: none',
                         live=False)
    drop: float = spec(0.0, '', 0.0, 0.9, 'fraction of the link messages lost (the receiver '
                       'holds the last value)', 'ASSUMPTION: none', live=False)
    channel_seed: int = spec(0, '', 0, 2 ** 31 - 1, 'seed of the jitter and loss draws',
                             'ASSUMPTION', live=False)
    passivity: str = spec('none', '', 0, 0, "delay-robust coupling: 'none' (the paper's) "
                          "or 'tdpa' (time-domain passivity observer and controller on "
                          'both ports, core/teleop/passivity.py)',
                          'Ryu, Artigas & Preusche 2010; Artigas et al. 2011', live=False,
                          choices=('none', 'tdpa'))
    drift_time_constant: float = spec(0.5, 's', 0.0, 100.0,
                                      "tdpa: time constant of the slave reference's return "
                                      'to the master position after the PC slowed it (the '
                                      'drift), within the energy budget; 0 = no return, '
                                      'below one sample = one sample',
                                      'ASSUMPTION: a few operator periods shorter than the '
                                      'free-motion cycle (1.3 s)', live=False)


def check_reference_reach(reference: 'ReferenceParams', rig: 'RigParams') -> None:
    """
    Raise ParameterError unless the ``reference`` group's y_d stays within the stroke.

    The bound is +-rig.stroke/2: the rod cannot follow a reference beyond its end
    stops.  (Between the soft limits, +-(stroke/2 - safety.soft_limit_margin), and the
    stops a reference is allowed: it trips the soft limit, as the safety tests do on
    purpose.)  A reference that cannot be built raises its own error, keyed
    ``reference.<key>``.
    """
    from .experiments.references import make_reference
    try:
        lo, hi = make_reference(reference.spec_dict()).extent()
    except ValueError as exc:
        raise ParameterError(f'reference.{exc}') from None
    limit = rig.stroke / 2
    if max(-lo, hi) > limit:
        raise ParameterError(
            f'reference ({reference.kind}): y_d reaches [{lo:.4g}, {hi:.4g}] m, beyond the '
            f'stroke +-rig.stroke/2 = +-{limit:g} m; keep the reference inside it')


def check_groups(groups: dict) -> dict:
    """
    Cross-group consistency of ``{group: ParamSet}`` (only the groups present).

    The initial position lies inside the rig's stroke; the reference stays within the
    stroke (:func:`check_reference_reach`); the model overrides give a valid rig;
    filter cutoffs lie below the Nyquist rate of the sample clock.
    """
    rig, plant, sampling = groups.get('rig'), groups.get('plant'), groups.get('sampling')
    if rig is not None and plant is not None and abs(plant.initial_position) > rig.stroke / 2:
        raise ParameterError(f'plant.initial_position {plant.initial_position} m lies outside '
                             f'+-rig.stroke/2 = +-{rig.stroke / 2} m')
    if rig is not None and 'reference' in groups:
        check_reference_reach(groups['reference'], rig)
    if rig is not None and 'model' in groups:
        groups['model'].resolve(rig)
    if sampling is not None:
        nyquist = 0.5 / sampling.period
        for g, name in (('estimator', 'velocity_cutoff'), ('estimator', 'acceleration_cutoff'),
                        ('force', 'filter_cutoff'), ('teleop', 'derivative_cutoff')):
            v = getattr(groups.get(g), name, 0.0)
            if v >= nyquist:
                raise ParameterError(f'{g}.{name} = {v} Hz is not below the Nyquist rate '
                                     f'{nyquist:g} Hz of sampling.period {sampling.period} s')
    return groups


@dataclass(frozen=True)
class ArmingParams(ParamSet):
    """
    When the valve side may arm (core/safety/arming.py): the plausibility rule of a sample.

    Read by every valve-side node (plant_sim, valve_driver) and by sensor_driver's
    activation.  Supply pressure is inferred from the two chamber sensors (the rig has
    no supply sensor): with every valve closed a sealed chamber above the exhaust
    pressure was charged by the supply, one above the supply is a wrong regulator or
    sensor.
    """

    group = 'arming'
    supply_fraction: float = spec(0.25, '', 0.0, 1.0,
                                  'supply present when the higher chamber pressure is at '
                                  'least P_E + supply_fraction (P_S - P_E)',
                                  'ASSUMPTION: a quarter of the supply span, 150 noise std '
                                  'above P_E at the default 300 Pa; the simulated chambers '
                                  'start half way (plant.initial_pressure_*)')
    supply_margin: float = spec(0.1, '', 0.0, 10.0,
                                'a chamber above P_S (1 + supply_margin) refuses arming: '
                                'the supply or a sensor is not what rig.supply_pressure says',
                                'ASSUMPTION: 10 % regulator tolerance')
    position_margin: float = spec(0.0, 'm', 0.0, 1.0,
                                  'arm only with |y| <= rig.stroke/2 - position_margin '
                                  '(inside the stroke)', 'ASSUMPTION: the end stops')


#: The rig's four analogue sensors, in the order of a sample (hardware/sensors.py).
SENSOR_NAMES = ('position', 'pressure_p', 'pressure_n', 'load_cell')


@dataclass(frozen=True)
class SensorParams(ParamSet):
    """
    The rig's analogue sensors on a Linux IIO ADC (sensor_driver, docs/sensor_driver.md).

    Per sensor: the ADC channel, a linear calibration value = offset + gain * volts
    (SI units: metres in the centred frame, pascals absolute, newtons), the span of
    plausible values and the noise the sensor shows at rest (stuck-channel rule and
    the published variance).  Calibrate on the rig with ``pneumatic_calibrate``.
    """

    group = 'sensors'
    device: str = spec('ads8688', '', 0, 0,
                       "IIO device: its 'name' or 'label' file, or 'iio:deviceN'",
                       'ASSUMPTION: TI ADS8688 (16 bit, +-10.24 V, driver ti-ads8688), '
                       'like the 16-bit +-10 V DS1104 ADC of Sec. V-A', read_only=True)
    sysfs_root: str = spec('/sys/bus/iio/devices', '', 0, 0,
                           'folder holding the iio:deviceN folders',
                           'kernel ABI (Documentation/ABI/testing/sysfs-bus-iio)',
                           read_only=True)
    dev_root: str = spec('/dev', '', 0, 0,
                         'folder holding the buffered character devices iio:deviceN',
                         'kernel ABI', read_only=True)
    buffered: bool = spec(False, '', 0, 1,
                          'read scans from the buffered character device (scan_elements, '
                          'buffer/enable) instead of one in_voltageY_raw file per channel',
                          'option: needs a driver with a buffer and a trigger',
                          read_only=True)
    buffer_length: int = spec(64, 'scans', 2, 65536, 'buffered: buffer/length',
                              'ASSUMPTION: 128 ms at 500 Hz', read_only=True)
    trigger: str = spec('', '', 0, 0,
                        "buffered: trigger name written to trigger/current_trigger; '' = "
                        'leave it as configured', 'rig setup', read_only=True)
    scan_timeout: float = spec(0.01, 's', 1e-3, 10.0,
                               'buffered: no new scan for this long is the fault '
                               'adc_no_scan (nothing is published meanwhile)',
                               'ASSUMPTION: 5 samples at 500 Hz')
    stuck_window: int = spec(25, 'samples', 2, 100000,
                             'a channel whose raw code is bit-identical for this many '
                             'samples is stuck (when its noise makes that improbable)',
                             'ASSUMPTION: 50 ms at 500 Hz, as safety.sensor_timeout')
    velocity_cutoff: float = spec(60.0, 'Hz', 1.0, 240.0,
                                  'Butterworth cutoff of the position before the difference '
                                  'that gives joint_states velocity (logging only)',
                                  'ASSUMPTION: as estimator.velocity_cutoff',
                                  read_only=True)
    position_channel: int = spec(0, '', 0, 255, 'ADC channel Y (in_voltageY) of the LVDT',
                                 'rig wiring', read_only=True)
    position_offset: float = spec(0.0, 'm', -10.0, 10.0,
                                  'LVDT: position y at 0 V (centred frame)',
                                  'ASSUMPTION: LVDT zeroed at mid-stroke; calibrate')
    position_gain: float = spec(0.006, 'm/V', -1e3, 1e3, 'LVDT: dy/dV (nonzero)',
                                'ASSUMPTION: a +-60 mm LVDT over +-10 V; calibrate')
    position_min: float = spec(-0.055, 'm', -10.0, 10.0, 'LVDT span: lowest plausible y',
                               'ASSUMPTION: 5 mm past the end stop (stroke 100 mm, Table V); '
                               '-9.2 V, inside the ADC range: a railed input is outside')
    position_max: float = spec(0.055, 'm', -10.0, 10.0, 'LVDT span: highest plausible y',
                               'ASSUMPTION: as position_min')
    position_noise: float = spec(2e-5, 'm', 0.0, 1.0, 'LVDT noise std at rest',
                                 'ASSUMPTION: as plant.position_noise; measure with '
                                 'pneumatic_calibrate measure')
    pressure_p_channel: int = spec(1, '', 0, 255, 'ADC channel of the chamber P sensor',
                                   'rig wiring', read_only=True)
    pressure_p_offset: float = spec(0.0, 'Pa', -1e7, 1e7, 'P_P (absolute) at 0 V',
                                    'ASSUMPTION: 0-10 bar absolute sensor, 0-10 V; '
                                    'calibrate')
    pressure_p_gain: float = spec(1e5, 'Pa/V', -1e8, 1e8, 'dP_P/dV (nonzero)',
                                  'ASSUMPTION: 0-10 bar absolute over 0-10 V; calibrate')
    pressure_p_min: float = spec(2e4, 'Pa', 0.0, 1e8, 'lowest plausible P_P (absolute, > 0)',
                                 'ASSUMPTION: 0.2 bar abs; a broken wire (0 V) reads 0 Pa')
    pressure_p_max: float = spec(1e6, 'Pa', 0.0, 1e8, 'highest plausible P_P (absolute)',
                                 'ASSUMPTION: the 10 bar sensor range')
    pressure_p_noise: float = spec(300.0, 'Pa', 0.0, 1e6, 'P_P sensor noise std at rest',
                                   'ASSUMPTION: as plant.pressure_noise; measure')
    pressure_n_channel: int = spec(2, '', 0, 255, 'ADC channel of the chamber N sensor',
                                   'rig wiring', read_only=True)
    pressure_n_offset: float = spec(0.0, 'Pa', -1e7, 1e7, 'P_N (absolute) at 0 V',
                                    'ASSUMPTION: as pressure_p_offset')
    pressure_n_gain: float = spec(1e5, 'Pa/V', -1e8, 1e8, 'dP_N/dV (nonzero)',
                                  'ASSUMPTION: as pressure_p_gain')
    pressure_n_min: float = spec(2e4, 'Pa', 0.0, 1e8, 'lowest plausible P_N (absolute, > 0)',
                                 'ASSUMPTION: as pressure_p_min')
    pressure_n_max: float = spec(1e6, 'Pa', 0.0, 1e8, 'highest plausible P_N (absolute)',
                                 'ASSUMPTION: as pressure_p_max')
    pressure_n_noise: float = spec(300.0, 'Pa', 0.0, 1e6, 'P_N sensor noise std at rest',
                                   'ASSUMPTION: as plant.pressure_noise; measure')
    load_cell_channel: int = spec(3, '', 0, 255, 'ADC channel of the load cell amplifier',
                                  'rig wiring', read_only=True)
    load_cell_offset: float = spec(0.0, 'N', -1e5, 1e5,
                                   'load cell: external force along +y at 0 V',
                                   'ASSUMPTION: amplifier zeroed unloaded; calibrate')
    load_cell_gain: float = spec(25.0, 'N/V', -1e6, 1e6,
                                 'load cell: dF/dV (nonzero; sign: a push along +y reads '
                                 'positive)', 'ASSUMPTION: ELPF +-250 N over +-10 V (Sec. '
                                 'V-A names the model, not its range); calibrate')
    load_cell_min: float = spec(-250.0, 'N', -1e6, 1e6, 'lowest plausible load-cell force',
                                'ASSUMPTION: the +-250 N range')
    load_cell_max: float = spec(250.0, 'N', -1e6, 1e6, 'highest plausible load-cell force',
                                'ASSUMPTION: the +-250 N range')
    load_cell_noise: float = spec(0.05, 'N', 0.0, 1e3, 'load cell noise std at rest',
                                  'ASSUMPTION: as plant.force_noise; measure')

    def sensor(self, name: str) -> tuple:
        """Return (channel, offset, gain, min, max, noise) of sensor ``name``."""
        return tuple(getattr(self, f'{name}_{k}')
                     for k in ('channel', 'offset', 'gain', 'min', 'max', 'noise'))

    def check_consistency(self) -> None:
        """Nonzero gains, min < max, positive pressure spans, distinct channels."""
        for name in SENSOR_NAMES:
            _, _, gain, lo, hi, _ = self.sensor(name)
            if gain == 0.0:
                raise ParameterError(f'sensors.{name}_gain must not be 0')
            if not lo < hi:
                raise ParameterError(f'sensors.{name}_min ({lo}) must be below '
                                     f'sensors.{name}_max ({hi})')
        for name in ('pressure_p', 'pressure_n'):
            if not getattr(self, f'{name}_min') > 0.0:
                raise ParameterError(f'sensors.{name}_min must be > 0 Pa (absolute)')
        channels = [getattr(self, f'{name}_channel') for name in SENSOR_NAMES]
        if len(set(channels)) != len(channels):
            raise ParameterError(f'sensors: the four channels must differ, got {channels}')


#: Every parameter group by name: the one group-to-class map.
GROUPS = {cls.group: cls for cls in (
    RigParams, PlantParams, ModelParams, SamplingParams, EstimatorParams, MBCParams,
    SCParams, StiffnessParams, ForceParams, PwmParams, OperatorParams, SafetyParams,
    ReferenceParams, TeleopParams, SensorParams, ArmingParams)}
