"""
The nine functional valve modes (paper Table I, MODEL.md section 1).

Mode ``Mi`` is index ``i - 1`` in every 9-vector (duty cycles, jerks).  The other 7
of the 16 valve combinations open supply and exhaust of one chamber together; they
are never commanded and :func:`is_forbidden` names them.
"""

from typing import Sequence

#: U1..U4 per mode M1..M9 (U1 supply->P, U2 P->exhaust, U3 supply->N, U4 N->exhaust).
MODE_VALVES = (
    (0, 0, 0, 0),  # M1 close / close
    (1, 0, 0, 0),  # M2 pressurise P
    (0, 1, 0, 0),  # M3 vent P
    (0, 0, 0, 1),  # M4 vent N
    (0, 0, 1, 0),  # M5 pressurise N
    (1, 0, 0, 1),  # M6 pressurise P, vent N ("push and pull")
    (0, 1, 1, 0),  # M7 vent P, pressurise N ("pull and push")
    (0, 1, 0, 1),  # M8 vent both
    (1, 0, 1, 0),  # M9 pressurise both
)
MODE_NAMES = tuple(f'M{i}' for i in range(1, 10))
N_MODES = 9

#: Mode sets by mode count (MODEL.md s.1): 3 {M1,M6,M7}; 5 adds M2, M5; 7 adds M3, M4.
MODE_SETS = {
    3: (1, 6, 7),
    5: (1, 2, 5, 6, 7),
    7: (1, 2, 3, 4, 5, 6, 7),
    9: (1, 2, 3, 4, 5, 6, 7, 8, 9),
}

_BY_VALVES: dict[tuple, int] = {v: i + 1 for i, v in enumerate(MODE_VALVES)}


def valves_of(mode: int) -> tuple:
    """Valve states (U1, U2, U3, U4) of mode number 1..9."""
    return MODE_VALVES[mode - 1]


def mode_of(valves: Sequence[int]) -> int:
    """Mode number 1..9 of a valve tuple, or 0 if the combination is forbidden."""
    return _BY_VALVES.get(tuple(int(u) for u in valves), 0)


def is_forbidden(valves: Sequence[int]) -> bool:
    """Tell whether supply and exhaust of one chamber are open together (U1&U2, U3&U4)."""
    u1, u2, u3, u4 = valves
    return bool((u1 and u2) or (u3 and u4))


def switches_between(a: Sequence[int], b: Sequence[int]) -> int:
    """Count the valves that change state going from valve tuple a to b."""
    return sum(1 for x, y in zip(a, b) if bool(x) != bool(y))
