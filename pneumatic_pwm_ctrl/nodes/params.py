"""
ROS parameters generated from the core ParamSet classes and from core/loop/graph.py.

``declare_param_set(node, PlantParams, 'plant', defaults)`` declares ``plant.load_mass``
etc. with a ParameterDescriptor built from the field metadata (description with
unit and source, FloatingPointRange / IntegerRange from [lo, hi], read_only for the
fields that may not change while running) and returns the validated ParamSet.  A
:class:`NodeParams` owns every group of a node and one on-set callback that
validates a change with ``ParamSet.from_dict`` and the cross-group checks
(core.params.check_groups), rejecting it whole with the reason, and hands the new
groups to the node's ``on_change`` (which passes them to its core block), so gains
change while running.  ``use_sim_time`` follows ``clock_mode`` and is refused while
running (a lockstep run that left sim time would go on unnoticed).
"""

import math

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)

from ..core.experiments.scenarios import load_scenario
from ..core.loop import graph
from ..core.loop.assembly import build
from ..core.loop.wiring import Part
from ..core.params import check_groups, GROUPS, ParameterError


def _float_range(lo, hi):
    lo = -1e308 if lo == -math.inf else float(lo)
    hi = 1e308 if hi == math.inf else float(hi)
    return [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]


def descriptor(name, default, desc, read_only=False, rng=None, unit='', source='',
               choices=None):
    """Return a ParameterDescriptor: description with unit and source, range, read_only."""
    text = desc
    if unit:
        text += f' [{unit}]'
    if source:
        text += f' (source: {source})'
    d = ParameterDescriptor(name=name, description=text, read_only=bool(read_only))
    if choices:
        d.additional_constraints = 'one of: ' + ', '.join(choices)
    if rng is not None and not isinstance(default, (bool, str, tuple, list)):
        if isinstance(default, float):
            d.floating_point_range = _float_range(*rng)
        elif isinstance(default, int):
            d.integer_range = [IntegerRange(from_value=int(rng[0]), to_value=int(rng[1]),
                                            step=1)]
    return d


def _ros_value(v):
    """Return a ParamSet value as a ROS parameter value (tuples as float lists)."""
    return [float(x) for x in v] if isinstance(v, tuple) else v


def declare_param_set(node, cls, prefix, defaults=None):
    """Declare every field of ParamSet ``cls`` as ``prefix.field``; return the ParamSet."""
    base = defaults if defaults is not None else cls()
    live = set(cls.live_fields())
    values = {}
    for name, _, unit, lo, hi, desc, source, _ in cls.describe():
        default = getattr(base, name)
        m = cls.metadata(name)
        rng = None if isinstance(default, (bool, str, tuple)) or m['inherit'] else (lo, hi)
        d = descriptor(f'{prefix}.{name}', _ros_value(default), desc, name not in live, rng,
                       unit, source, m['choices'])
        values[name] = node.declare_parameter(f'{prefix}.{name}', _ros_value(default),
                                              d).value
    try:
        return cls.from_dict(values)
    except ParameterError as exc:
        raise ParameterError(f'{node.get_name()}: {exc}') from None


class NodeParams:
    """
    The declared parameters of one node: its node-level parameters and its groups.

    ``groups``: {prefix: ParamSet} (current values, from the ``scenario`` parameter's
    groups for this node's namespace, then the ROS overrides); ``values``: {name: value}
    of the node-level parameters.  ``on_change({prefix: new_paramset, ...})`` is called
    after a validated change of groups; ``on_value(name, value)`` for a node-level one.
    """

    def __init__(self, node, node_kind, overrides=None):
        self.node = node
        self.kind = node_kind
        spec = graph.NODES[node_kind]
        self.values = {}
        for p in graph.COMMON:
            self._declare(p, p.default)
        self.scenario = load_scenario(self.values['scenario']) if self.values['scenario'] \
            else None
        if callable(overrides):
            overrides = overrides(self.scenario)
        overrides = overrides or {}
        for p in spec['params']:
            self._declare(p, overrides.get(p.name, p.default))
        self._spec_params = {p.name: p for p in graph.COMMON + spec['params']}
        base = self.scenario.groups(node.get_namespace()) if self.scenario else {}
        self.groups = {}
        for g in spec['groups']:
            self.groups[g] = declare_param_set(node, GROUPS[g], g, base.get(g))
        try:
            check_groups(self.groups)
        except ParameterError as exc:
            raise ParameterError(f'{node.get_name()}: {exc}') from None
        self.on_change = None
        self.on_value = None
        node.add_on_set_parameters_callback(self._on_set)

    def _declare(self, p, default):
        d = descriptor(p.name, default, p.desc, p.read_only, p.range, choices=p.choices)
        value = self.node.declare_parameter(p.name, default, d).value
        if p.choices and value not in p.choices:
            raise ParameterError(f'{self.node.get_name()}: {p.name} = {value!r}: use one '
                                 f'of {", ".join(p.choices)}')
        self.values[p.name] = value

    def __getitem__(self, name):
        """Return a node-level parameter value."""
        return self.values[name]

    def block(self, **kwargs):
        """
        Return this node's block, made as the offline runner makes it (core.loop.assembly.build).

        The part is the node's kind and namespace with its node-level parameters (a
        core.loop.wiring Part's params are these ROS parameters), its groups are the
        node's declared ones and its scenario the ``scenario`` parameter's, so the node
        and an offline run hold the same object from one mapping; ``kwargs`` go to build
        (a plant's ``arming``).
        """
        part = Part(self.kind, self.node.get_namespace(),
                    {name: self.values[name] for name in self._spec_params})
        return build(part, self.groups, self.scenario, **kwargs)

    @property
    def lockstep(self):
        """Tell whether the node runs on the lockstep sample clock."""
        return self.values['clock_mode'] == 'lockstep'

    def _on_set(self, params):
        """Validate a set request; reject it whole with the reason, else apply it."""
        changes = {}
        node_level = {}
        for p in params:
            if p.name == 'use_sim_time':
                return SetParametersResult(
                    successful=False, reason=f'use_sim_time follows clock_mode '
                    f'{self.values["clock_mode"]!r} and is fixed while the node runs')
            if p.name in self._spec_params:
                sp = self._spec_params[p.name]
                if sp.choices and p.value not in sp.choices:
                    return SetParametersResult(
                        successful=False, reason=f'{p.name}: use one of {sp.choices}')
                node_level[p.name] = p.value
                continue
            prefix, _, field = p.name.partition('.')
            if prefix in self.groups:
                if p.type_ == ParameterType.PARAMETER_NOT_SET:
                    return SetParametersResult(successful=False,
                                               reason=f'{p.name} cannot be undeclared')
                changes.setdefault(prefix, {})[field] = p.value
        new = {}
        try:
            for prefix, vals in changes.items():
                new[prefix] = type(self.groups[prefix]).from_dict(vals,
                                                                  base=self.groups[prefix])
            check_groups(dict(self.groups, **new))
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.groups.update(new)
        if new and self.on_change is not None:
            self.on_change(new)
        for name, v in node_level.items():
            self.values[name] = v
            if self.on_value is not None:
                self.on_value(name, v)
        return SetParametersResult(successful=True)
