"""
Rewrite multi-line docstrings so the summary starts on the second line (pep257 D213).

Usage: python tools/fix_d213.py FILE...
"""

import re
import sys

PATTERN = re.compile(r'^(\s*)("""|r""")(\S.*)$')


def fix(text):
    """Return text with every multi-line triple-quoted opening moved to its own line."""
    out = []
    for line in text.split('\n'):
        m = PATTERN.match(line)
        if m and not m.group(3).endswith('"""'):
            out.append(f'{m.group(1)}{m.group(2)}')
            out.append(f'{m.group(1)}{m.group(3)}')
        else:
            out.append(line)
    return '\n'.join(out)


if __name__ == '__main__':
    for path in sys.argv[1:]:
        with open(path) as fh:
            src = fh.read()
        new = fix(src)
        if new != src:
            with open(path, 'w') as fh:
                fh.write(new)
            print('fixed', path)
