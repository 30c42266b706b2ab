"""
ROS parameters generated from the core ParamSet classes and from nodes/spec.py.

``declare_param_set(node, PlantParams, 'plant', defaults)`` declares ``plant.mass``
etc. with a ParameterDescriptor built from the field metadata (description with
unit and source, FloatingPointRange / IntegerRange from [lo, hi], read_only from
the field or from spec.LIVE_UNSAFE) and returns the validated ParamSet.  A
:class:`NodeParams` owns every group of a node and one on-set callback that
validates a change with ``ParamSet.from_dict`` (rejecting it with the reason) and
hands the new ParamSet to the node's hook, so gains change while running.
"""

import math

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)

from . import spec as graph_spec
from ..core.params import ParameterError
from ..core.scenarios import load_scenario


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
    if rng is not None and not isinstance(default, bool):
        if isinstance(default, float):
            d.floating_point_range = _float_range(*rng)
        elif isinstance(default, int):
            d.integer_range = [IntegerRange(from_value=int(rng[0]), to_value=int(rng[1]),
                                            step=1)]
    return d


def declare_param_set(node, cls, prefix, defaults=None, unsafe=()):
    """Declare every field of ParamSet ``cls`` as ``prefix.field``; return the ParamSet."""
    base = defaults if defaults is not None else cls()
    values = {}
    for name, _, unit, lo, hi, desc, source, ro in cls.describe():
        default = getattr(base, name)
        rng = None if isinstance(default, (bool, str)) else (lo, hi)
        d = descriptor(f'{prefix}.{name}', default, desc, ro or name in unsafe, rng, unit,
                       source)
        values[name] = node.declare_parameter(f'{prefix}.{name}', default, d).value
    try:
        return cls.from_dict(values)
    except ParameterError as exc:
        raise ParameterError(f'{node.get_name()}: {exc}') from None


def scenario_defaults(name):
    """Return the Scenario named by the ``scenario`` parameter, or None for ''."""
    return load_scenario(name) if name else None


class NodeParams:
    """
    The declared parameters of one node: spec'd node parameters and ParamSet groups.

    ``groups``: {prefix: ParamSet} (current values); ``values``: {name: value} of the
    node-level parameters.  ``on_change(prefix, new_paramset)`` is called after a
    validated change of a group; ``on_value(name, value)`` for a node-level one.
    """

    def __init__(self, node, node_kind, group_source_param=None, overrides=None):
        self.node = node
        self.kind = node_kind
        spec = graph_spec.NODES[node_kind]
        self.values = {}
        for p in graph_spec.COMMON:
            self._declare(p, p.default)
        self.scenario = scenario_defaults(self.values['scenario'])
        if callable(overrides):
            overrides = overrides(self.scenario)
        overrides = overrides or {}
        for p in spec['params']:
            self._declare(p, overrides.get(p.name, p.default))
        self._spec_params = {p.name: p for p in graph_spec.COMMON + spec['params']}
        self.groups = {}
        group_source_param = group_source_param or {}
        for g in spec['groups']:
            cls = graph_spec.GROUP_CLASSES[g]
            source = self.values[group_source_param[g]] if g in group_source_param else g
            base = self.scenario.build(source) if self.scenario is not None else None
            self.groups[g] = declare_param_set(node, cls, g, base,
                                               graph_spec.LIVE_UNSAFE.get(g, ()))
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

    def _on_set(self, params):
        """Validate a set request; reject it whole with the reason, else apply it."""
        changes = {}
        node_level = {}
        for p in params:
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
        for prefix, vals in changes.items():
            cls = type(self.groups[prefix])
            try:
                new[prefix] = cls.from_dict(vals, base=self.groups[prefix])
            except ParameterError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        for prefix, ps in new.items():
            self.groups[prefix] = ps
            if self.on_change is not None:
                self.on_change(prefix, ps)
        for name, v in node_level.items():
            self.values[name] = v
            if self.on_value is not None:
                self.on_value(name, v)
        return SetParametersResult(successful=True)
