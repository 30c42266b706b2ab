"""
Compiled kernels on demand: numba only in the processes that run a plant or a law.

``@kernel`` registers a plain-Python function and returns it unchanged, so importing
a module that defines kernels never imports numba (a scheduler, coordinator or recorder
process stays lean: numba costs ~57 MB and ~0.5 s per process).  :func:`compile_kernels`
(called by the first :class:`~pneumatic_pwm_ctrl.core.plant.cylinder.PneumaticPlant`
and by the laws' estimator, filters and profile rule) compiles every
registered kernel with ``numba.njit(cache=True)`` in registration order and rebinds
its name in each module namespace that holds the Python function, so kernels calling
kernels call compiled code, and Python callers that look the kernel up through its
module (``flow.valve_flows``) get it too.  Both paths compute the same IEEE
operations in the same order (no fastmath), and a test checks that they give
bit-identical runs.

``PNEUMATIC_NO_JIT=1`` (or no numba installed) keeps the pure-Python path everywhere.
"""

import os
import sys
from typing import Callable

_KERNELS: list = []    # (module name, function name, python function), in order
_compiled = False
_done = 0             # kernels compiled so far (a prefix of _KERNELS)


def kernel(fn: Callable) -> Callable:
    """Register a plain-Python function for compile_kernels; return it unchanged."""
    _KERNELS.append((fn.__module__, fn.__name__, fn))
    return fn


def jit_wanted() -> bool:
    """Return False when PNEUMATIC_NO_JIT=1 or numba is missing."""
    if os.environ.get('PNEUMATIC_NO_JIT') == '1':
        return False
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover - numba is an install requirement
        return False
    return True


def compiled() -> bool:
    """Return True once the kernels run compiled."""
    return _compiled


def compile_kernels() -> bool:
    """
    Compile every registered kernel (once each per process); return True if compiled.

    Kernels registered after a first call (a module imported later, e.g. core/loop/batch.py)
    are compiled by the next call.
    """
    global _compiled, _done
    if _compiled and _done == len(_KERNELS):
        return True
    if not jit_wanted():
        return False
    from numba import njit
    modules = {m for m, _, _ in _KERNELS}
    for mod_name, name, fn in _KERNELS[_done:]:
        jitted = njit(cache=True)(fn)
        for other in modules:
            namespace = vars(sys.modules[other])
            for key, value in list(namespace.items()):
                if value is fn:
                    namespace[key] = jitted
    _done = len(_KERNELS)
    _compiled = True
    return True
