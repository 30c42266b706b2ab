"""
One node's parameters as rows: its ``--help`` and docs/GRAPH.md print them.

The rows come from core/loop/graph.py (COMMON, the node's own parameters) and the
core ParamSet groups (spec.group_params: unit, range, source), followed by the
parameters every rclpy node has, so a row exists for every name of
spec.node_param_names.  No rclpy import here.
"""

from collections import namedtuple
import textwrap

from ..core.loop import graph as spec

#: name, default, unit ('' if none), constraint text ('[lo, hi]', 'a | b' or ''),
#: read_only, description (with the source of a group field in parentheses).
Row = namedtuple('Row', 'name default unit constraint read_only desc')

BUILTIN_ROWS = (
    Row('use_sim_time', False, '', '', True, 'rclpy built-in: use /clock; follows clock_mode '
        '(true in lockstep), fixed while running'),
    Row('start_type_description_service', True, '', '', True, 'rclpy built-in'),
)


def fmt(value):
    """Return a parameter value as the docs write it (YAML-like)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return f'{value:g}'
    if isinstance(value, str):
        return f"'{value}'"
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(fmt(x) for x in value) + ']'
    return str(value)


def rows(kind):
    """Return the Rows of node kind ``kind`` (a key of spec.NODES) in table order."""
    node = spec.NODES[kind]
    out = []
    for p in spec.COMMON + node['params']:
        if p.range:
            constraint = f'[{fmt(p.range[0])}, {fmt(p.range[1])}]'
        else:
            constraint = ' | '.join(p.choices) if p.choices else ''
        out.append(Row(p.name, p.default, '', constraint, bool(p.read_only), p.desc))
    for g in node['groups']:
        for name, default, unit, lo, hi, desc, source, ro in spec.group_params(g):
            constraint = '' if isinstance(default, (bool, str)) else f'[{fmt(lo)}, {fmt(hi)}]'
            if spec.GROUPS[g].metadata(name.split('.', 1)[1])['inherit']:
                constraint = f'-1 or {constraint}'
            out.append(Row(name, default, unit, constraint, bool(ro),
                           desc + (f' ({source})' if source else '')))
    out.extend(BUILTIN_ROWS)
    return out


def help_text(kind, width=79):
    """
    Return the parameter list of ``--help`` for node kind ``kind``.

    One entry per parameter: ``name = default unit, range [lo, hi] (or one of:
    a | b), read-only`` and the description wrapped below it.
    """
    lines = [f'parameters of {kind} (--ros-args -p NAME:=VALUE, or --params-file FILE):']
    for r in rows(kind):
        head = f'  {r.name} = {fmt(r.default)}'
        if r.unit:
            head += f' {r.unit}'
        if r.constraint.startswith(('[', '-1 or')):
            head += f', range {r.constraint}'
        elif r.constraint:
            head += f', one of: {r.constraint}'
        if r.read_only:
            head += ', read-only'
        lines.append(head)
        lines.extend(textwrap.wrap(r.desc, width, initial_indent=' ' * 6,
                                   subsequent_indent=' ' * 6))
    return '\n'.join(lines)
