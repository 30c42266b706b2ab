"""
package.xml declares every dependency the code imports, with its rosdep key.

Every .py file of the package, of test/ and of the developer tools (scripts/,
bench/, tools/) is parsed (ast: imports at module level, in functions, in
try/except) and each third-party top-level import is looked up in
pneumatic_pwm_ctrl/deps.py: the package's imports need an exec_depend, test/'s a
test_depend or an exec_depend.  The message packages named in the graph table
(core/loop/graph.py, loaded by name at run time) count as package imports.  The other
way round, package.xml declares no key that no code needs, and pip's
install_requires / requirements-dev.txt hold the PyPI names.
"""

import ast
from pathlib import Path
import sys
import xml.etree.ElementTree as ET

from pneumatic_pwm_ctrl import deps
from pneumatic_pwm_ctrl.core import topics
from pneumatic_pwm_ctrl.core.loop import graph as spec
import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = 'pneumatic_pwm_ctrl'
STDLIB = set(sys.stdlib_module_names) | deps.STDLIB_EXTRA
#: Scope -> the directories whose .py files it covers.
SCOPES = {'exec': [PACKAGE], 'test': ['test'], 'dev': ['scripts', 'bench', 'tools']}


def imports_of(path):
    """Return the top-level names a file imports absolutely (anywhere in it)."""
    tree = ast.parse(path.read_text(encoding='utf-8'), str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split('.')[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split('.')[0])
    return names


def third_party(scope):
    """Return {import name: [files]} of the third-party imports of one scope."""
    # bench/ imports the graph harness of test/ (test/harness.py) by path.
    local = {p.stem for d in SCOPES[scope] + ['test'] for p in (REPO / d).glob('*.py')}
    out = {}
    for d in SCOPES[scope]:
        for path in sorted((REPO / d).rglob('*.py')):
            for name in imports_of(path):
                if name in STDLIB or name == PACKAGE or name in local:
                    continue
                out.setdefault(name, []).append(str(path.relative_to(REPO)))
    return out


def spec_message_packages():
    """Return the message packages of every type in the graph table."""
    types = [t.type for node in spec.NODES.values() for t in node['topics']]
    types += list(topics.ACTUATOR_TOPICS.values())
    return {t.split('/')[0] for t in types if t.count('/') == 2}


def declared():
    """Return {tag: set of keys} of package.xml's dependency tags."""
    root = ET.parse(REPO / 'package.xml').getroot()
    out = {}
    for tag in ('depend', 'exec_depend', 'test_depend', 'build_depend',
                'buildtool_depend', 'build_export_depend'):
        out[tag] = {e.text.strip() for e in root.findall(tag)}
    return out


def key_of(name):
    """Return the rosdep key that installs import ``name`` (following ``via``)."""
    seen = set()
    while name not in seen:
        seen.add(name)
        dep = deps.IMPORTS[name]
        if dep.key:
            return dep.key
        assert dep.via, f'{name}: deps.py gives neither a key nor a via'
        name = dep.via
    raise AssertionError(f'{name}: via loop in deps.py')


def setup_install_requires():
    """Return the install_requires names of setup.py (parsed, not run)."""
    tree = ast.parse((REPO / 'setup.py').read_text(encoding='utf-8'))
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == 'install_requires':
            return {ast.literal_eval(e) for e in node.value.elts}
    raise AssertionError('setup.py has no install_requires')


def dev_requirements():
    """Return the requirement names of requirements-dev.txt."""
    names = set()
    for line in (REPO / 'requirements-dev.txt').read_text(encoding='utf-8').splitlines():
        line = line.split('#', 1)[0].strip()
        if line:
            names.add(line.split('[')[0].split('=')[0].split('<')[0].split('>')[0].strip())
    return names


def test_import_scan_sees_imports_inside_functions_and_try(tmp_path):
    src = tmp_path / 'm.py'
    src.write_text('import os\ntry:\n    from numba import njit\nexcept ImportError:\n'
                   '    pass\n\n\ndef f():\n    import gpiod.line\n    from . import x\n'
                   '    from std_srvs.srv import Trigger\n', encoding='utf-8')
    assert imports_of(src) == {'os', 'numba', 'gpiod', 'std_srvs'}


@pytest.mark.parametrize('scope', sorted(SCOPES))
def test_every_import_is_in_the_map(scope):
    names = set(third_party(scope))
    if scope == 'exec':
        names |= spec_message_packages()
    missing = sorted(names - set(deps.IMPORTS))
    assert not missing, f'imports without an entry in pneumatic_pwm_ctrl/deps.py: {missing}'


def test_package_imports_are_exec_depends():
    have = declared()
    run = have['exec_depend'] | have['depend']
    needed = {}
    for name, files in third_party('exec').items():
        needed.setdefault(key_of(name), files[0])
    for pkg in spec_message_packages():
        needed.setdefault(key_of(pkg), 'core/loop/graph.py (message type)')
    missing = sorted(f'{k} (imported in {f})' for k, f in needed.items() if k not in run)
    assert not missing, f'package.xml lacks <exec_depend>: {missing}'


def test_test_imports_are_declared():
    have = declared()
    ok = have['exec_depend'] | have['depend'] | have['test_depend']
    missing = sorted(f'{key_of(n)} (imported in {f[0]})' for n, f in third_party('test').items()
                     if key_of(n) not in ok)
    assert not missing, f'package.xml lacks <test_depend>: {missing}'
    dev = sorted(f'{key_of(n)} ({f[0]})' for n, f in third_party('dev').items()
                 if key_of(n) not in ok)
    assert not dev, f'the developer tools import undeclared packages: {dev}'


def test_package_xml_declares_only_what_is_imported():
    used = {key_of(n) for scope in SCOPES for n in third_party(scope)}
    used |= {key_of(p) for p in spec_message_packages()}
    have = declared()
    stale = sorted(k for tag in have.values() for k in tag if k not in used)
    assert not stale, f'package.xml declares keys no code imports: {stale}'
    assert set(deps.rosdep_keys()) >= {k for tag in have.values() for k in tag}


def test_package_imports_are_test_depend_only_where_tests_use_them():
    """An import of the package itself must not hide as a test_depend only."""
    have = declared()
    test_only = have['test_depend'] - have['exec_depend'] - have['depend']
    wrong = sorted(key_of(n) for n in third_party('exec') if key_of(n) in test_only)
    assert not wrong, f'run-time imports declared only as test_depend: {wrong}'


def test_pip_names_are_in_setup_and_requirements():
    requires = setup_install_requires()
    missing = sorted(d.pip for n, d in deps.IMPORTS.items()
                     if n in third_party('exec') and d.pip and not d.via and not d.optional
                     and d.pip not in requires)
    assert not missing, f'setup.py install_requires lacks {missing}'
    dev = dev_requirements() | requires
    missing = sorted(d.pip for n, d in deps.IMPORTS.items()
                     if n in third_party('test') and d.pip and not d.via and not d.optional
                     and d.pip not in dev)
    assert not missing, f'requirements-dev.txt lacks {missing}'


def test_pip_keys_are_named_as_such():
    """A key that rosdep resolves to pip ends in -pip (rosdep convention), and says so."""
    for name, d in deps.IMPORTS.items():
        if d.key and d.key.endswith('-pip'):
            assert 'pip only' in d.note, name
        if 'pip only' in d.note:
            assert d.key is None or d.key.endswith('-pip'), name


def test_package_xml_is_valid_for_catkin_pkg():
    try:
        from catkin_pkg.package import parse_package
    except ImportError:
        pytest.skip('catkin_pkg is not installed')
    pkg = parse_package(str(REPO / 'package.xml'))
    pkg.validate()
    assert pkg.licenses == ['Apache-2.0']
    assert 'example' not in pkg.maintainers[0].email
    license_text = (REPO / 'LICENSE').read_text(encoding='utf-8')
    assert 'Apache License' in license_text and 'Version 2.0, January 2004' in license_text
    assert 'END OF TERMS AND CONDITIONS' in license_text
