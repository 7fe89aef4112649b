"""The compiled analytical model in one namespace (``from spinweb.core.analytical import
kernels as K``): the layouts and the entry points of the integrator, for the Python driver
and the sizing search's kernels."""

from __future__ import annotations

from .driver import initial_mode_jit, integrate_jit  # noqa: F401  (the namespace)
from .layout import *  # noqa: F403  (the index constants, by their names)
