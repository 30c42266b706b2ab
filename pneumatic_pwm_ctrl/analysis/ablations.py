"""
Ablations: plant and law variants that isolate why a comparison does or does not hold.

Each variant is a set of parameter-group overrides (ROS-parameter groups of
core.experiments.scenarios) and optionally a plant variant (:data:`PLANT_VARIANTS`), a plant
class the runner builds in place of core.plant.cylinder.PneumaticPlant
(``core.loop.experiment.run(..., factories={'plant_sim': cls})``), for the one effect no
parameter reaches:

* ``disturbance``: an unmodelled force on the piston, band-limited white noise
  (2nd-order Butterworth, ``DISTURBANCE_CUTOFF_HZ``) of ``DISTURBANCE_RMS_N`` RMS, held
  per sample; the load cell does not see it (a rail or seal force, not a hand).
* ``load_in_loadcell``: the pulley weight of E6 (load_mass g) also appears in the load
  cell reading, as if the cord pulled through the load cell; a force-balance y''
  estimate then includes it (the default differentiated y'' does not use the load cell).

None of these changes the plant defaults: they are measurements of sensitivity,
reported beside the default results, never substituted for them.
"""

import numpy as np

from .paper import TABLE_VII
from ..core.laws.signals import Butterworth2
from ..core.params import (EstimatorParams, ForceParams, OperatorParams, PlantParams, RigParams,
                           SamplingParams, SCParams)
from ..core.plant.cylinder import GRAVITY, PneumaticPlant

DISTURBANCE_RMS_N = 0.3
DISTURBANCE_CUTOFF_HZ = 20.0
NOISE_OFF = {'position_noise': 0.0, 'pressure_noise': 0.0, 'force_noise': 0.0}
NOISE_X5 = {'position_noise': 1e-4, 'pressure_noise': 1500.0, 'force_noise': 0.25}
IDEAL_VALVES = {'opening_delay': 0.0, 'closing_delay': 0.0}
NO_FRICTION = {'coulomb_friction': 0.0, 'static_friction': 0.0}
FRICTION_X3 = {'coulomb_friction': 3.0, 'static_friction': 4.5}

#: The law-side ablation: the acceleration source the default does not use.
ACCEL_DEFAULT = EstimatorParams().acceleration_source
ACCEL_OTHER = 'differentiation' if ACCEL_DEFAULT == 'force_balance' else 'force_balance'
ACCEL_VARIANT = f'accel_{ACCEL_OTHER}'
ACCEL_TEXT = {'force_balance': "y'' from the force balance of the pressures and the load cell",
              'differentiation': "y'' by differentiating the Butterworth-filtered position"}


def _plants(values):
    """Return the same plant overrides for the single actuator and both of a pair."""
    return {'plant': dict(values)}


def _model_keeps(values):
    """Return rig overrides the controllers' model does not follow (it keeps the defaults)."""
    rig = RigParams()
    return {'rig': dict(values), 'model': {k: getattr(rig, k) for k in values}}


_RIG, _PLANT = RigParams(), PlantParams()
PWM_SLOTS_VARIANT = 10
DEAD_VOLUME_X5 = 1e-5
CONDUCTANCE_LOW = 4.3e-9     # the valve datasheet's low end
CONDUCTANCE_HIGH = 7.1e-9    # and its high end


def _conductances(value):
    return _model_keeps({f'conductance_{i}': value for i in range(1, 5)})


def _e(v):
    """Return v in :g form with a short exponent ('5e-9')."""
    return f'{v:g}'.replace('e-0', 'e-')


#: name -> (description, overrides, plant variant).  'default' is the rig as documented.
#: The descriptions state the variants' values and the defaults they replace.
VARIANTS = {
    'default': ('plant defaults (core/params.py)', {}, ''),
    'ideal_valves': (f'valve delays off ({1e3 * _RIG.opening_delay:g} ms / '
                     f'{1e3 * _RIG.closing_delay:g} ms -> 0)', _model_keeps(IDEAL_VALVES), ''),
    'no_friction': (f'guide-rail dry friction off (F_c {_PLANT.coulomb_friction:g} N, F_s '
                    f'{_PLANT.static_friction:g} N -> 0)', _plants(NO_FRICTION), ''),
    'friction_x3': (f'dry friction x3 (F_c {FRICTION_X3["coulomb_friction"]:g} N, F_s '
                    f'{FRICTION_X3["static_friction"]:g} N)', _plants(FRICTION_X3), ''),
    'no_noise': ('sensor noise off (LVDT, pressures, load cell)', _plants(NOISE_OFF), ''),
    'noise_x5': (f'sensor noise x5 (LVDT {1e6 * NOISE_X5["position_noise"]:g} um, pressure '
                 f'{NOISE_X5["pressure_noise"]:g} Pa, load cell {NOISE_X5["force_noise"]:g} N)',
                 _plants(NOISE_X5), ''),
    'pwm_10_slots': (f'PWM duty resolution {1 / PWM_SLOTS_VARIANT:g} (period_slots '
                     f'{PWM_SLOTS_VARIANT}: {1e3 * PWM_SLOTS_VARIANT * SamplingParams().period:g}'
                     ' ms period)', {'pwm': {'period_slots': PWM_SLOTS_VARIANT}}, ''),
    'dead_volume_x5': (f'dead volume x5 ({1e6 * DEAD_VOLUME_X5:g} cm^3 per side, plant and '
                       'model)', {'rig': {'dead_volume_p': DEAD_VOLUME_X5,
                                          'dead_volume_n': DEAD_VOLUME_X5}}, ''),
    'conductance_low': (f'valve conductance {_e(CONDUCTANCE_LOW)} (datasheet low end; model '
                        f'keeps {_e(_RIG.conductance_1)})', _conductances(CONDUCTANCE_LOW), ''),
    'conductance_high': (f'valve conductance {_e(CONDUCTANCE_HIGH)} (datasheet high end; '
                         f'model keeps {_e(_RIG.conductance_1)})',
                         _conductances(CONDUCTANCE_HIGH), ''),
    'disturbance': (f'unmodelled force disturbance {DISTURBANCE_RMS_N} N RMS, '
                    f'{DISTURBANCE_CUTOFF_HZ:g} Hz band', {}, 'disturbance'),
    ACCEL_VARIANT: (f'law side: {ACCEL_TEXT[ACCEL_OTHER]} (estimator.acceleration_source '
                    f"'{ACCEL_OTHER}') instead of the default's {ACCEL_TEXT[ACCEL_DEFAULT]}",
                    {'estimator': {'acceleration_source': ACCEL_OTHER}}, ''),
}

#: Variants also run on E4-E6 (one seed): the ones that move E4-E6 comparisons.
SWEEP_VARIANTS = ('no_friction', 'ideal_valves', 'noise_x5', 'pwm_10_slots', ACCEL_VARIANT)

#: Variants of E6 alone (one seed; their E5 reference is LOAD_REFERENCE's, else the
#: default's).  Only a force-balance y'' reads the load cell, so with a differentiated
#: default the load-cell variant also switches to the force balance.
_LOAD_TEXT = ('the load cell measures the pulley weight too (the estimator then sees it); '
              'plant otherwise unchanged')
if ACCEL_DEFAULT == 'force_balance':
    LOAD_VARIANTS = {'loadcell_sees_load': (_LOAD_TEXT, {}, 'load_in_loadcell')}
    LOAD_REFERENCE = {}
else:
    LOAD_VARIANTS = {'fb_loadcell_sees_load': (
        f"force-balance y'' (as `{ACCEL_VARIANT}`), and {_LOAD_TEXT}",
        {'estimator': {'acceleration_source': 'force_balance'}}, 'load_in_loadcell')}
    LOAD_REFERENCE = {'fb_loadcell_sees_load': ACCEL_VARIANT}

#: SC threshold variants (SC runs only; MBC results are the default's): sensitivity of
#: the SC comparisons to the thresholds the E1 tuning chose.  The earlier tuning rule
#: (stage 2: no limit cycle at rest) gave eps 3 with the force-balance y'' and eps 20
#: with the differentiated one (commit 84d37fb); the rule of analysis/sctune.py now
#: (bounded rest, the closed-loop test's limits) gives eps 0.5, beta 50, and with the
#: SC rows of Table VII (x2) as stage 2 it gives eps 10, beta 100.  The one equal to
#: the core default is left out.
SC_ROWS_FACTOR = 2.0
_SC_CANDIDATES = {
    'sc_eps_20': ("(the earlier tuning rule, no limit cycle at rest, with y'' from "
                  'differentiation)', 20.0, 70.0),
    'sc_eps_3': ("(the earlier tuning rule with the force-balance y'')", 3.0, 70.0),
    'sc_eps_10': (f'(stage 2 with the SC rows of Table VII x{SC_ROWS_FACTOR:g}: '
                  + ', '.join(f'{SC_ROWS_FACTOR * TABLE_VII[c]["steady_rms_mm"]:.1f} / '
                              f'{SC_ROWS_FACTOR * TABLE_VII[c]["steady_oscillation_mm"]:.1f} '
                              f'mm {c}' for c in ('SC3', 'SC7')) + ')', 10.0, 100.0),
    'sc_low_eps': ('', 1.0, 70.0),
}
SC_VARIANTS = {k: (f'SC eps {e:g}, beta {b:g} m/s^2 {why}'.strip(),
                   {'sc': {'epsilon': e, 'beta': b}})
               for k, (why, e, b) in _SC_CANDIDATES.items()
               if (e, b) != (SCParams().epsilon, SCParams().beta)}

#: Variants of the master force loop (E7, investigation b): ``lc_*`` on the core default
#: (the load-cell force, e_f = -F_h - F_env), ``p_*`` on the actuator force from the
#: chamber pressures (``force.force_source: pressures``, the law before that default).
_P = {'force': {'force_source': 'pressures'}}


def _with_p(groups):
    out = {g: dict(v) for g, v in groups.items()}
    out.setdefault('force', {}).update(_P['force'])
    return out


_F, _OP = ForceParams(), OperatorParams()
FILTER_LOW_HZ, FILTER_HIGH_HZ = 5.0, 20.0
OMEGA_F_HIGH = 150.0
HAND_STIFF = 1000.0
WIDE_BAND = {'epsilon': 2.0, 'beta': 5.0}
HAND_OLD = {'stiffness': 300.0, 'damping': 10.0}    # the hand before issue 14
_FORCE_CHANGES = {
    'no_noise': ('sensor noise off (both actuators)',
                 {'master_plant': NOISE_OFF, 'slave_plant': NOISE_OFF}),
    'ideal_valves': ('master valve delays off', {'master_rig': IDEAL_VALVES}),
    'filter_5hz': (f'force-error Butterworth {FILTER_LOW_HZ:g} Hz ({_F.filter_cutoff:g} Hz)',
                   {'force': {'filter_cutoff': FILTER_LOW_HZ}}),
    'filter_20hz': (f'force-error Butterworth {FILTER_HIGH_HZ:g} Hz ({_F.filter_cutoff:g} Hz)',
                    {'force': {'filter_cutoff': FILTER_HIGH_HZ}}),
    'omega_f_150': (f'w_f {OMEGA_F_HIGH:g} rad/s ({_F.omega:g}): less weight on e_f"',
                    {'force': {'omega': OMEGA_F_HIGH}}),
    'hand_stiff': (f'hand stiffness {HAND_STIFF:g} N/m ({_OP.stiffness:g})',
                   {'operator': {'stiffness': HAND_STIFF}}),
    'wide_band': (f'eps {WIDE_BAND["epsilon"]:g} N, beta {WIDE_BAND["beta"]:g} N '
                  f'(floors {_F.epsilon:g}, {_F.beta:g})', {'force': dict(WIDE_BAND)}),
    'paper_bands': (f"the paper's bands {_F.epsilon:g} / {_F.beta:g} N as they are "
                    '(force.band_rule fixed; default: sized by the force step per sample)',
                    {'force': {'band_rule': 'fixed'}}),
    'hand_old': (f'the hand before issue 14: massless, {HAND_OLD["stiffness"]:g} N/m, '
                 f'{HAND_OLD["damping"]:g} N s/m',
                 {'operator': dict(HAND_OLD), 'master_plant': {'coupled_mass': 0.0}}),
    'hand_still': ('the hand holds still (no free motion, no push)',
                   {'operator': {'amplitude': 0.0, 'push_depth': 0.0}}),
}
FORCE_VARIANTS = {'default': ('core default: load-cell force, e_f = -F_h - F_env', {}, '')}
for _k in ('no_noise', 'filter_5hz', 'filter_20hz', 'omega_f_150', 'hand_stiff', 'wide_band',
           'hand_still', 'paper_bands', 'hand_old'):
    FORCE_VARIANTS[f'lc_{_k}'] = (f'load cell, {_FORCE_CHANGES[_k][0]}', _FORCE_CHANGES[_k][1],
                                  '')
FORCE_VARIANTS['pressures'] = ('actuator force from the pressures (force_source pressures)',
                               dict(_P), '')
for _k in ('no_noise', 'ideal_valves', 'filter_5hz', 'filter_20hz', 'omega_f_150',
           'hand_stiff', 'wide_band', 'hand_still', 'paper_bands'):
    FORCE_VARIANTS[f'p_{_k}'] = (f'pressures, {_FORCE_CHANGES[_k][0]}',
                                 _with_p(_FORCE_CHANGES[_k][1]), '')


class LoadInLoadCellPlant(PneumaticPlant):
    """PneumaticPlant whose load cell also reads the pulley weight load_mass g."""

    def external_force(self):
        """Return the load-cell force plus the weight of the load on the pulley (N)."""
        return super().external_force() + self.params.load_mass * GRAVITY


class DisturbedPlant(PneumaticPlant):
    """PneumaticPlant with an unmeasured band-limited random force on the piston."""

    rms = DISTURBANCE_RMS_N
    cutoff = DISTURBANCE_CUTOFF_HZ

    def __init__(self, rig=None, params=None, seed=0):
        super().__init__(rig, params, seed)
        self._drng = np.random.default_rng(10_000 + seed)
        fs = 500.0
        self._filt = Butterworth2(self.cutoff, fs)
        self._filt.reset(0.0)
        # white-noise std giving ``rms`` after the filter (noise bandwidth ~ 1.11 fc)
        self._gain = self.rms / np.sqrt(1.11 * self.cutoff / (fs / 2))

    def advance(self, t_end, f_ext=0.0):
        """Integrate to t_end with the disturbance added; the load cell reads f_ext."""
        d = self._filt(self._gain * self._drng.standard_normal())
        super().advance(t_end, f_ext + d)
        self._f_ext = f_ext


#: The plant variants by name (``Job.plant_variant``): the class the runner builds instead.
PLANT_VARIANTS = {'disturbance': DisturbedPlant, 'load_in_loadcell': LoadInLoadCellPlant}
