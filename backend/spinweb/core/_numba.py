"""Numba configuration shared by the compiled kernels.

``cache=True`` needs a writable cache directory. Unless the user set ``NUMBA_CACHE_DIR``,
spinweb points it at ``$XDG_CACHE_HOME/spinweb/numba`` (``~/.cache/spinweb/numba``) so an
installed, read-only package still caches its kernels. Set ``NUMBA_DISABLE_JIT=1`` to run the
kernels as plain Python (coverage, debugging).
"""

from __future__ import annotations

import os
from pathlib import Path

if "NUMBA_CACHE_DIR" not in os.environ:
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    cache_dir = base / "spinweb" / "numba"
    try:
        cache_dir.mkdir(parents=True, exist_ok=True)
        os.environ["NUMBA_CACHE_DIR"] = str(cache_dir)
    except OSError:  # pragma: no cover - read-only home: numba falls back to __pycache__
        pass

import numba

njit = numba.njit

__all__ = ["njit"]
