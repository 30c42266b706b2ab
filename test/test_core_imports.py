"""
core/ has the paper's shape and no import cycle, counting imports inside functions (issue 24).

core/ is a handful of subpackages, each saying in its __init__ docstring what it owns;
the cycle core/laws/position.py <-> core/laws/excitation.py (a lazy import in the law
dispatch) went with core/laws/controllers.py; this keeps it gone for every module.
"""

import ast
import os

CORE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                    'pneumatic_pwm_ctrl', 'core')
SUBPACKAGES = {'plant', 'laws', 'pwm', 'loop', 'teleop', 'safety', 'experiments'}


def _modules():
    """Return {dotted name under core: file path} of every module (packages as their name)."""
    mods = {}
    for root, _, files in os.walk(CORE):
        rel = os.path.relpath(root, CORE)
        pkg = [] if rel == '.' else rel.split(os.sep)
        for f in files:
            if f.endswith('.py'):
                name = pkg + ([] if f == '__init__.py' else [f[:-3]])
                mods['.'.join(name)] = os.path.join(root, f)
    return mods


def _edges():
    mods = _modules()
    edges = {m: set() for m in mods}
    for m, path in mods.items():
        is_pkg = path.endswith('__init__.py')
        pkg = m.split('.') if is_pkg else m.split('.')[:-1]
        pkg = [p for p in pkg if p]
        for node in ast.walk(ast.parse(open(path).read())):
            if not isinstance(node, ast.ImportFrom) or node.level == 0:
                continue
            base = pkg[:len(pkg) - (node.level - 1)] if node.level > 1 else list(pkg)
            target = '.'.join(base + ([node.module] if node.module else []))
            if target in mods:
                edges[m].add(target)
            for alias in node.names:
                sub = f'{target}.{alias.name}' if target else alias.name
                if sub in mods:
                    edges[m].add(sub)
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
    assert edges['laws.controllers'] >= {'laws.position', 'laws.excitation'}
    assert edges['loop.assembly'] >= {'plant.cylinder', 'safety.guard', 'laws.registry'}


def test_core_is_its_subpackages_and_the_parameter_table():
    top = {f for f in os.listdir(CORE) if f != '__pycache__'}
    modules = {f for f in top if f.endswith('.py')}
    assert modules == {'__init__.py', 'params.py', 'topics.py', '_jit.py'}
    assert top - modules == SUBPACKAGES
    for pkg in SUBPACKAGES:
        doc = ast.get_docstring(ast.parse(open(os.path.join(CORE, pkg, '__init__.py')).read()))
        assert doc and len(doc.split()) > 20, f'core/{pkg}/__init__.py says what it owns'
        for f in os.listdir(os.path.join(CORE, pkg)):
            if f.endswith('.py') and f != '__init__.py':
                assert f'``{f[:-3]}``' in doc, f'core/{pkg}/__init__.py names {f}'
