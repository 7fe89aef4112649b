"""Numba configuration shared by the compiled kernels.

``cache=True`` needs a writable cache directory. Unless the user set ``NUMBA_CACHE_DIR``,
spinweb uses ``$XDG_CACHE_HOME/spinweb/numba`` (``~/.cache/spinweb/numba``), so an installed,
read-only package still caches its kernels.

**The cache is keyed by the kernels' source.** Numba checks a cached kernel only against its
own source file's time stamp, not against the files of the kernels it calls: after an update
of ``control_kernels.py`` alone, the cached ``analytical.driver`` would still run the old
torque law, silently. spinweb therefore puts the cache in a subfolder named after a hash of
every source file of ``spinweb.core`` that defines compiled kernels (``kernels-<hash>``, below
``NUMBA_CACHE_DIR`` whether the user set it or not): any change of a kernel file gives a fresh
cache, and two versions of spinweb on one machine never share compiled code.

Set ``NUMBA_DISABLE_JIT=1`` to run the kernels as plain Python (coverage, debugging).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_CORE = Path(__file__).resolve().parent
_MARK = "kernels-"


def kernel_source_hash(root: Path = _CORE) -> str:
    """A short hash of the source of every module under ``root`` (``spinweb.core``) that uses
    ``njit``."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        data = path.read_bytes()
        if b"njit" in data:
            h.update(path.relative_to(root).as_posix().encode())
            h.update(data)
    return h.hexdigest()[:16]


def _cache_dir() -> Path:
    given = os.environ.get("NUMBA_CACHE_DIR")
    if given:
        base = Path(given)
        if base.name.startswith(_MARK):  # already keyed (a child process inherits it)
            return base
    else:
        home = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
        base = home / "spinweb" / "numba"
    return base / f"{_MARK}{kernel_source_hash()}"


try:
    _dir = _cache_dir()
    _dir.mkdir(parents=True, exist_ok=True)
    os.environ["NUMBA_CACHE_DIR"] = str(_dir)
except OSError:  # pragma: no cover - read-only home: numba falls back to __pycache__
    pass

import numba  # noqa: E402  (after NUMBA_CACHE_DIR is set: numba reads it on import)

if "NUMBA_CACHE_DIR" in os.environ:  # numba imported earlier read the old value
    numba.config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]  # type: ignore[attr-defined]

njit = numba.njit

__all__ = ["kernel_source_hash", "njit"]
