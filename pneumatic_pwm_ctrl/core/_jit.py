"""
numba's njit when numba is importable, else a no-op decorator (same results, slower).

Set PNEUMATIC_NO_JIT=1 to run the pure-Python path (used by the tests to check that
both paths agree).
"""

import os

try:
    if os.environ.get('PNEUMATIC_NO_JIT') == '1':
        raise ImportError('disabled by PNEUMATIC_NO_JIT')
    from numba import njit as _njit
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised with PNEUMATIC_NO_JIT=1
    _njit = None
    HAVE_NUMBA = False


def njit(*args, **kwargs):
    """Compile with numba if available; otherwise return the function unchanged."""
    if HAVE_NUMBA:
        return _njit(*args, **kwargs)
    if args and callable(args[0]):
        return args[0]
    return lambda fn: fn
