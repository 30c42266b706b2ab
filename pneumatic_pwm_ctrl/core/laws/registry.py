"""
The control laws by name: one registry, every other list derived from it (issue 23).

Each :class:`Law` says what a name means: its family (``MBC``: PWM-averaged sliding
control, eqs. (11)-(18) corrected, core/laws/position.py; ``SC``: the switched baseline,
Sec. IV; ``FORCE``: the master's force switching law, App. A, core/laws/force.py;
``EXCITE``: the identification excitation, core/laws/excitation.py), its valve modes (3,
5, 7 or 9: Tables II-IV), its parameter group, whether it commands a duty cycle
over a PWM period (``pwm``: the MBC; the others choose one mode per sample and the
scheduler runs one-slot periods, MODEL.md s.5), and its role (``position`` or
``force``).  Adding a law is one entry here plus its class.

Plain data: importing this module imports no law (core/loop/graph.py reads it without
the plant's kernels).
"""

from collections import namedtuple

#: name: the law's name; family: MBC | SC | FORCE | EXCITE; modes: valve modes;
#: group: its parameter group; pwm: duty cycle over a PWM period; role: position |
#: force; doc: one line with the paper's reference.
Law = namedtuple('Law', 'name family modes group pwm role doc')

_ENTRIES = (
    Law('MBC3', 'MBC', 3, 'mbc', True, 'position', '3-mode PWM sliding control (Table II)'),
    Law('MBC5', 'MBC', 5, 'mbc', True, 'position', '5-mode PWM sliding control (Table III)'),
    Law('MBC7', 'MBC', 7, 'mbc', True, 'position', '7-mode PWM sliding control (Table IV)'),
    Law('MBC9', 'MBC', 9, 'mbc', True, 'position',
        '9-mode stiffness holding (M8/M9, core/laws/stiffness.py)'),
    Law('SC3', 'SC', 3, 'sc', False, 'position', '3-mode switched control (Sec. IV)'),
    Law('SC7', 'SC', 7, 'sc', False, 'position', '7-mode switched control (Sec. IV)'),
    Law('EXCITE', 'EXCITE', 7, 'mbc', False, 'position',
        'identification excitation (core/laws/excitation.py)'),
    Law('FORCE3', 'FORCE', 3, 'force', False, 'force', 'master force law, 3 modes (App. A)'),
    Law('FORCE7', 'FORCE', 7, 'force', False, 'force', 'master force law, 7 modes (App. A)'),
)

#: name -> Law
LAWS = {law.name: law for law in _ENTRIES}
#: the position_controller's laws
POSITION_LAWS = tuple(n for n, law in LAWS.items() if law.role == 'position')
#: the position laws the paper compares (E1-E6, the reproduction, the closed-loop tests)
PAPER_POSITION_LAWS = ('SC3', 'SC7', 'MBC3', 'MBC7')


def law(name: str) -> Law:
    """Return the Law of ``name`` (case-insensitive); raise ValueError naming the choices."""
    try:
        return LAWS[str(name).upper()]
    except KeyError:
        raise ValueError(f'unknown law {name!r}: use {", ".join(LAWS)}') from None


def force_law_name(modes: int) -> str:
    """Return the master force law of ``modes`` valve modes (FORCE3 or FORCE7)."""
    name = f'FORCE{int(modes)}'
    law(name)
    return name
