"""
core/ has no import cycle, counting the imports inside functions (issue 24).

The cycle core/position.py <-> core/excitation.py (a lazy import in the law
dispatch) went with core/controllers.py; this keeps it gone for every module.
"""

import ast
import os

CORE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                    'pneumatic_pwm_ctrl', 'core')


def _edges():
    mods = {f[:-3] for f in os.listdir(CORE) if f.endswith('.py') and f != '__init__.py'}
    edges = {m: set() for m in mods}
    for m in mods:
        tree = ast.parse(open(os.path.join(CORE, m + '.py')).read())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                if node.module:
                    target = node.module.split('.')[0]
                    if target in mods:
                        edges[m].add(target)
                else:
                    edges[m].update(a.name for a in node.names if a.name in mods)
    return edges


def test_core_imports_form_no_cycle():
    edges = _edges()
    state = {}

    def visit(m, path):
        state[m] = 'open'
        for n in sorted(edges[m]):
            assert state.get(n) != 'open', ' -> '.join(path + [m, n])
            if n not in state:
                visit(n, path + [m])
        state[m] = 'done'

    for m in sorted(edges):
        if m not in state:
            visit(m, [])
    assert edges['controllers'] >= {'position', 'excitation'}
