"""
The paper's experiments E1-E7 (docs/EXPERIMENTS.md) as named scenarios, and YAML loading.

Positions are in the centred frame (y = paper position - 50 mm).  Where the paper
does not give a timing (hold times, sawtooth period) the value is an ASSUMPTION
stated in the scenario's description.

A scenario or parameter file is ROS-parameter YAML (``--ros-args --params-file``
shape): one top-level node name (any, or ``/**``) holding ``ros__parameters`` with the
group ``scenario`` and any parameter group of core.params.GROUPS, plus the pair's side
overrides ``master_plant`` / ``slave_plant`` (plant fields for one side of the pair,
on top of ``plant``) and ``master_rig`` / ``slave_rig`` (the same for ``rig``).  The
scenario key ``params`` names parameter files (relative to the scenario file, e.g. a
cylinder's ``rig`` group, config/cylinder_25x200.yaml) whose groups come before the
file's own.  See README, "Scenario files".
"""

import copy
from dataclasses import dataclass, field, replace
import math
import os
from typing import Callable, Optional

import yaml

from .metrics import amplitude_from_reference
from .references import check_reference_spec, make_reference
from ..params import check_groups, GROUPS as PARAM_GROUPS, ParameterError, ReferenceParams

#: Scenario-level override groups: name -> (parameter group, pair side namespace).
SIDE_GROUPS = {'master_plant': ('plant', '/master'), 'slave_plant': ('plant', '/slave'),
               'master_rig': ('rig', '/master'), 'slave_rig': ('rig', '/slave')}
#: Every group a scenario or parameter file may hold.
GROUPS = dict(PARAM_GROUPS, **{k: PARAM_GROUPS[g] for k, (g, _) in SIDE_GROUPS.items()})
SCENARIO_KEYS = {'name', 'base', 'description', 'kind', 'duration', 'amplitude', 'reference',
                 'disturbance', 'params'}


@dataclass
class Scenario:
    """One experiment: reference, duration, and parameter overrides per group."""

    name: str
    description: str
    kind: str                      # 'position' or 'teleop'
    duration: float                # s
    amplitude: Optional[float]     # m, the denominator of the RMS % (None: from reference)
    reference: Optional[dict] = None   # make_reference() spec, position scenarios
    params: dict = field(default_factory=dict)
    disturbance: Optional[dict] = None   # external force on the piston: {kind: step, time, force}

    def with_overrides(self, groups: dict) -> 'Scenario':
        """Return a copy with group overrides merged on top (later wins)."""
        merged = copy.deepcopy(self.params)
        for g, vals in (groups or {}).items():
            merged.setdefault(g, {}).update(vals)
        return replace(self, params=merged)

    def build(self, group: str):
        """Return the validated parameter set of ``group`` (master/slave_plant on plant)."""
        cls = GROUPS[group]
        if group in SIDE_GROUPS:
            base = cls.from_dict(self.params.get(SIDE_GROUPS[group][0], {}))
            return cls.from_dict(self.params.get(group, {}), base=base)
        if group == 'reference':
            base = cls.from_dict(self.params.get('reference', {}))
            return cls.from_dict(_reference_fields(self.reference), base=base)
        return cls.from_dict(self.params.get(group, {}))

    def groups(self, namespace: Optional[str] = None) -> dict:
        """
        Return {group: ParamSet} of every parameter group for a node in ``namespace``.

        For '/master' and '/slave' the ``plant`` group carries the side's overrides
        (``master_plant`` / ``slave_plant``).  Checked across groups (params.check_groups).
        """
        out = {g: self.build(g) for g in PARAM_GROUPS}
        for side_group, (group, ns) in SIDE_GROUPS.items():
            if namespace == ns:
                out[group] = self.build(side_group)
        return check_groups(out)

    def validate(self, where: str = 'scenario') -> 'Scenario':
        """
        Check everything a run will build, before it starts; return self.

        Every parameter group and the cross-group checks (params.check_groups), the
        reference (its table read and fitted), the disturbance, the duration (at
        least two samples) and, for a pair, the operator's pattern.  A missing
        amplitude is derived from the reference
        (core.experiments.metrics.amplitude_from_reference).
        Raises ParameterError '<where>: <key>: <problem>'.
        """
        ref = None
        if self.kind != 'teleop':
            try:
                ref = make_reference(self.reference)
            except ValueError as exc:
                raise ParameterError(f'{where}: scenario.reference.{exc}') from None
        try:
            for g in GROUPS:
                self.build(g)
            for ns in (None, '/master', '/slave'):
                self.groups(ns)
        except ParameterError as exc:
            raise ParameterError(f'{where}: {exc}') from None
        dt = self.build('sampling').period
        if not self.duration >= 2 * dt:
            raise ParameterError(f'{where}: scenario.duration: {self.duration!r} s is shorter '
                                 f'than two samples of sampling.period ({dt!r} s)')
        make_disturbance(self.disturbance, where)
        if self.kind == 'teleop':
            from ..teleop.operator import OperatorIntent
            try:
                OperatorIntent(self.build('operator'), self.duration)
            except ValueError as exc:
                raise ParameterError(f'{where}: scenario.duration: {exc}') from None
            return self
        if self.amplitude is None:
            n = max(2, int(round(self.duration / dt)))
            assert ref is not None         # made above for every non-teleop kind
            amp = amplitude_from_reference([ref.sample(k * dt)[0] for k in range(n)])
            if not amp > 0:
                raise ParameterError(f'{where}: scenario.amplitude: the reference is constant; '
                                     f'give the amplitude (m) the RMS % is relative to')
            self.amplitude = amp
        return self


def _reference_fields(spec):
    """Return the ReferenceParams fields of a scenario's reference dict (None: none)."""
    if not spec:
        return {}
    out = dict(spec)
    if 'levels' in out and not isinstance(out['levels'], (list, tuple)):
        raise ParameterError(f'reference.levels must be a list, got {out["levels"]!r}')
    unknown = set(out) - {f for f, *_ in ReferenceParams.describe()}
    if unknown:
        raise ParameterError(f'unknown reference key(s) {sorted(unknown)}')
    return out


E2_CENTRE = 0.035 - 0.05

SCENARIOS = {
    'E1': Scenario(
        'E1', '4 cm steps around mid-stroke (Fig. 5, Table VI); hold 2 s ASSUMPTION',
        'position', 12.0, 0.04, {'kind': 'steps', 'levels': [0.02, -0.02], 'hold': 2.0},
        {'plant': {'initial_position': -0.02}}),
    'E2': Scenario(
        'E2', '50 steps of 1.5 cm about 35 mm (Fig. 6, Tables VII-VIII); hold 1 s ASSUMPTION',
        'position', 50.0, 0.015,
        {'kind': 'steps', 'hold': 1.0,
         'levels': [E2_CENTRE + 0.015, E2_CENTRE, E2_CENTRE - 0.015, E2_CENTRE]},
        {'plant': {'initial_position': E2_CENTRE}}),
    'E3': Scenario(
        'E3', 'largest steps, 7 cm (Fig. 7, Table IX); hold 3 s ASSUMPTION',
        'position', 12.0, 0.07, {'kind': 'steps', 'levels': [0.035, -0.035], 'hold': 3.0},
        {'plant': {'initial_position': -0.035}}),
    'E4': Scenario(
        'E4', 'sawtooth 7 cm, model mass 1.4 kg (Fig. 8, Table X); period 4 s ASSUMPTION; '
        'set rig.mass to 0.9 / 1.4 / 1.9', 'position', 20.0, 0.07,
        {'kind': 'sawtooth', 'low': -0.035, 'high': 0.035, 'period': 4.0},
        {'plant': {'initial_position': -0.035}, 'model': {'mass': 1.4}}),
    'E5': Scenario(
        'E5', 'sine 20 mm, 10 s (eq. (31), Figs. 9-10); set the frequency 0.1-3 Hz',
        'position', 10.0, 0.02, {'kind': 'sine', 'amplitude': 0.02, 'frequency': 1.5}),
    'E6': Scenario(
        'E6', 'E5 with 0.5 kg on the pulley (Figs. 11-13); plant.load_mass 0.5 or 1.0',
        'position', 10.0, 0.02, {'kind': 'sine', 'amplitude': 0.02, 'frequency': 1.5},
        {'plant': {'load_mass': 0.5}}),
    'E7': Scenario(
        'E7', 'force-position teleoperation, soft wall at 14.5 mm, 20 s (Fig. 15)',
        'teleop', 20.0, 0.014, None,
        {'slave_plant': {'wall_enabled': True},
         # The operator's hand grips the master handle: its mass moves with the piston
         # beyond the load cell (van Beek et al. 2015, M 0.554 kg; plant.coupled_mass).
         'master_plant': {'coupled_mass': 0.55}}),
}


def make_disturbance(spec: Optional[dict], where: str = 'scenario') -> Optional[Callable]:
    """
    Return f(t) -> external force on the piston (N, along +y) from a scenario spec.

    None gives no force; {kind: step, time: T, force: F} gives F from time T on
    (T, F finite).  Anything else raises ParameterError '<where>: scenario.disturbance...'.
    """
    if spec is None:
        return None
    key = f'{where}: scenario.disturbance'
    if not isinstance(spec, dict) or spec.get('kind') != 'step':
        raise ParameterError(f'{key}: use {{kind: step, time: T, force: F}}, got {spec!r}')
    unknown = sorted(set(spec) - {'kind', 'time', 'force'}, key=str)
    if unknown:
        raise ParameterError(f'{key}.{unknown[0]}: not a key of a step; known: kind, time, '
                             f'force')
    t_step = scenario_number(spec, 'time', f'{key}.', 's', lo=-1e6, hi=1e6)
    force = scenario_number(spec, 'force', f'{key}.', 'N', lo=-1e5, hi=1e5)
    return lambda t: force if t >= t_step else 0.0


def scenario_number(section: dict, key: str, prefix: str, unit: str, lo: float = 0.0,
                    hi: float = 1e6, lo_open: bool = False) -> float:
    """
    Return section[key] as a finite float in [lo, hi] or raise ParameterError.

    The message is '<prefix><key>: <problem>'; YAML 1.1's unquoted 2e-06 (a string)
    is read as the number it spells.
    """
    if key not in section:
        raise ParameterError(f'{prefix}{key}: missing ({unit})')
    v = section[key]
    if isinstance(v, str):
        try:
            v = float(v)
        except ValueError:
            pass
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ParameterError(f'{prefix}{key}: must be a number ({unit}), got {v!r}')
    v = float(v)
    if not math.isfinite(v):
        raise ParameterError(f'{prefix}{key}: {v!r} is not finite')
    if v < lo or v > hi or (lo_open and v == lo):
        raise ParameterError(f'{prefix}{key}: {v!r} {unit} is outside '
                             f'{"(" if lo_open else "["}{lo:g}, {hi:g}]')
    return v


def read_param_yaml(path: str) -> dict:
    """Return the ros__parameters dict of a ROS-parameter YAML file (one node)."""
    if not os.path.isfile(path):
        raise ParameterError(f'{path}: no such file')
    try:
        with open(path) as fh:
            doc = yaml.safe_load(fh)
    except yaml.YAMLError as exc:
        raise ParameterError(f'{path}: not valid YAML ({str(exc).splitlines()[0]})') from None
    if not isinstance(doc, dict) or len(doc) == 0:
        raise ParameterError(f'{path}: expected "<node>: {{ros__parameters: ...}}"')
    merged: dict = {}
    for node, body in doc.items():
        if not isinstance(body, dict) or 'ros__parameters' not in body:
            raise ParameterError(f'{path}: node {node!r} has no ros__parameters')
        params = body['ros__parameters'] or {}
        if not isinstance(params, dict):
            raise ParameterError(f'{path}: ros__parameters of {node!r} must be a mapping')
        for g, vals in params.items():
            merged.setdefault(g, {}).update(vals if isinstance(vals, dict) else {'': vals})
    return merged


def split_groups(raw: dict, path: str = 'parameters') -> tuple:
    """Check group names; return (scenario_section, {group: overrides})."""
    scen = raw.get('scenario', {})
    if '' in scen:
        raise ParameterError(f'{path}: scenario must be a mapping of scenario keys')
    groups = {}
    for g, vals in raw.items():
        if g == 'scenario':
            continue
        if g not in GROUPS:
            raise ParameterError(f'{path}: unknown parameter group {g!r}; known: '
                                 f'scenario, {", ".join(GROUPS)}')
        if not isinstance(vals, dict) or '' in vals:
            raise ParameterError(f'{path}: group {g!r} must be a mapping')
        groups[g] = vals
    bad = set(scen) - SCENARIO_KEYS
    if bad:
        raise ParameterError(f'{path}: unknown scenario key(s) {sorted(bad, key=str)}; known: '
                             f'{sorted(SCENARIO_KEYS)}')
    return scen, groups


def check_scenario_section(scen: dict, path: str) -> dict:
    """
    Return the scenario section's values checked and normalised, by key.

    Types and ranges of name, description, kind, duration, amplitude and base; the
    reference spec (relative CSV paths resolved against the directory of ``path``)
    and the disturbance.  Raises ParameterError '<path>: scenario.<key>: <problem>'.
    """
    out = {}
    pre = f'{path}: scenario.'
    for key in ('name', 'description'):
        if key in scen:
            if not isinstance(scen[key], str) or (key == 'name' and not scen[key].strip()):
                raise ParameterError(f'{pre}{key}: must be a {"non-empty " * (key == "name")}'
                                     f'string, got {scen[key]!r}')
            out[key] = scen[key]
    if 'base' in scen and not (isinstance(scen['base'], str) and scen['base'] in SCENARIOS):
        raise ParameterError(f'{pre}base: {scen["base"]!r} is not one of {", ".join(SCENARIOS)}')
    if 'kind' in scen:
        if not isinstance(scen['kind'], str) or scen['kind'] not in ('position', 'teleop'):
            raise ParameterError(f"{pre}kind: must be 'position' or 'teleop', got "
                                 f"{scen['kind']!r}")
        out['kind'] = scen['kind']
    if 'duration' in scen:
        out['duration'] = scenario_number(scen, 'duration', pre, 's', 0.0, 1e6, lo_open=True)
    if 'amplitude' in scen:
        out['amplitude'] = scenario_number(scen, 'amplitude', pre, 'm', 0.0, 1.0, lo_open=True)
    if 'reference' in scen:
        base_dir = os.path.dirname(os.path.abspath(path))
        try:
            out['reference'] = check_reference_spec(scen['reference'], base_dir)
        except ValueError as exc:
            raise ParameterError(f'{pre}reference.{exc}') from None
    if 'disturbance' in scen:
        make_disturbance(scen['disturbance'], path)
        out['disturbance'] = scen['disturbance']
    if 'params' in scen:
        files = scen['params']
        files = [files] if isinstance(files, str) else files
        if not isinstance(files, list) or not all(isinstance(f, str) and f for f in files):
            raise ParameterError(f'{pre}params: must be a file name or a list of them, got '
                                 f'{scen["params"]!r}')
        base_dir = os.path.dirname(os.path.abspath(path))
        out['params'] = [os.path.join(base_dir, f) for f in files]
    return out


def included_groups(paths) -> dict:
    """
    Return the merged groups of the parameter files a scenario names (``params``).

    Each file holds groups only (like a --params file); later files win.  Every group
    is checked on its own, so an error names the file it is in.
    """
    merged: dict = {}
    for path in paths:
        scen, groups = split_groups(read_param_yaml(path), path)
        if scen:
            raise ParameterError(f'{path}: a parameter file named by scenario.params holds '
                                 f'parameter groups only')
        for g, vals in groups.items():
            try:
                GROUPS[g].from_dict(vals)
            except ParameterError as exc:
                raise ParameterError(f'{path}: {exc}') from None
            merged.setdefault(g, {}).update(vals)
    return merged


def load_scenario(name_or_path: str) -> 'Scenario':
    """
    Load a named scenario (E1..E7) or a scenario YAML file, validated (Scenario.validate).

    A file's relative reference path is resolved against the file's directory; an
    amplitude it leaves out is derived from its reference when it sets one.
    """
    if name_or_path in SCENARIOS:
        return copy.deepcopy(SCENARIOS[name_or_path]).validate(name_or_path)
    if not (name_or_path.endswith(('.yaml', '.yml')) or os.path.exists(name_or_path)):
        raise ParameterError(f'unknown scenario {name_or_path!r}: use one of '
                             f'{", ".join(SCENARIOS)} or a YAML file')
    scen, groups = split_groups(read_param_yaml(name_or_path), name_or_path)
    values = check_scenario_section(scen, name_or_path)
    base = scen.get('base')
    sc = copy.deepcopy(SCENARIOS[base]) if base else Scenario(
        os.path.basename(name_or_path), '', 'position', 10.0, None, None, {})
    included = included_groups(values.pop('params', []))
    for key, v in values.items():
        setattr(sc, key, v)
    if 'reference' in values and 'amplitude' not in values:
        sc.amplitude = None     # the base's amplitude belongs to the base's reference
    if sc.kind == 'position' and sc.reference is None:
        raise ParameterError(f'{name_or_path}: scenario.reference: missing; a position '
                             f'scenario needs one (kind steps, sine, sawtooth or file)')
    return sc.with_overrides(included).with_overrides(groups).validate(name_or_path)
