"""
The README's Layout names every package, core's subpackages and modules, every top folder.

Issue 24's "where things are" map stays true: a package, a core module or a folder
added without a line in the map fails here.
"""

import os
import re

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PKG = os.path.join(REPO, 'pneumatic_pwm_ctrl')


def _layout():
    text = open(os.path.join(REPO, 'README.md')).read()
    block = text.split('## Layout', 1)[1].split('```', 2)[1]
    return block


def test_every_subpackage_has_its_line():
    block = _layout()
    for name in sorted(os.listdir(PKG)):
        if os.path.isfile(os.path.join(PKG, name, '__init__.py')):
            assert re.search(rf'^  {name}/ ', block, re.M), f'pneumatic_pwm_ctrl/{name}/'
        elif name.endswith('.py') and name != '__init__.py':
            assert name in block, f'pneumatic_pwm_ctrl/{name}'


def test_every_core_module_is_named():
    block = _layout()
    core = block.split('  core/', 1)[1].split('  launcher/', 1)[0]
    words = set(re.findall(r'[a-z_]+', core))
    root = os.path.join(PKG, 'core')
    for name in sorted(os.listdir(root)):
        if os.path.isfile(os.path.join(root, name, '__init__.py')):
            assert re.search(rf'^    {name}/ ', core, re.M), f'core/{name}/ has no line'
            line = re.split(r'\n {4}(?=\S)', core.split(f'    {name}/', 1)[1], 1)[0]
            for mod in sorted(os.listdir(os.path.join(root, name))):
                if mod.endswith('.py') and mod != '__init__.py':
                    assert mod[:-3] in line, f'core/{name}/{mod} is not on its line'
        elif name.endswith('.py') and name != '__init__.py':
            assert name[:-3] in words, f'core/{name} is not in the README layout'


def test_every_top_level_folder_is_named():
    first = ' '.join(_layout().strip().splitlines()[:2])
    for name in sorted(os.listdir(REPO)):
        path = os.path.join(REPO, name)
        if (os.path.isdir(path) and not name.startswith('.') and name != 'pneumatic_pwm_ctrl'
                and os.path.exists(os.path.join(REPO, '.git'))
                and _tracked(name)):
            assert f'{name}/' in first, f'{name}/ is not in the README layout'


def _tracked(name):
    import subprocess
    out = subprocess.run(['git', 'ls-files', name], cwd=REPO, capture_output=True, text=True)
    return out.returncode == 0 and bool(out.stdout.strip())
