"""
Build a position law from its name (core/laws/registry.py): the one dispatch of the laws.

Here, not in core/laws/position.py, so that the identification excitation (which builds
on the MBC of position.py) is imported without a cycle.
"""

from . import registry as laws
from .excitation import IdentificationExcitation
from .position import MBCController, SwitchedController

POSITION_LAWS = laws.POSITION_LAWS


def make_position_controller(name, sample_rate=500.0, mbc=None, sc=None, model=None,
                             estimator=None, stiffness=None):
    """Build 'MBC3' | 'MBC5' | 'MBC7' | 'MBC9' | 'SC3' | 'SC7' | 'EXCITE' (identification)."""
    entry = laws.LAWS.get(str(name).upper())
    if entry is None or entry.role != 'position':
        raise ValueError(f'unknown controller {name!r}: use {", ".join(POSITION_LAWS)}')
    if entry.family == 'EXCITE':
        return IdentificationExcitation(model, estimator, mbc, sample_rate)
    if entry.family == 'MBC':
        return MBCController(entry.modes, mbc, model, estimator, sample_rate, stiffness)
    return SwitchedController(entry.modes, sc, model, estimator, sample_rate)
