"""The numba cache is keyed by the kernels' source (spinweb.core._numba).

Numba checks a cached kernel only against its own file's time stamp, not against the files of
the kernels it calls, so a cache shared across versions of the kernels would run stale code.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from spinweb.core import _numba


def test_cache_folder_is_named_after_the_kernel_sources():
    folder = Path(os.environ["NUMBA_CACHE_DIR"])
    assert folder.name == f"kernels-{_numba.kernel_source_hash()}"
    import numba

    assert numba.config.CACHE_DIR == str(folder)


def test_hash_changes_with_any_kernel_file_and_only_those(tmp_path):
    root = tmp_path / "core"
    shutil.copytree(_numba._CORE, root, ignore=shutil.ignore_patterns("__pycache__"))
    h0 = _numba.kernel_source_hash(root)
    assert h0 == _numba.kernel_source_hash()
    callee = root / "control_kernels.py"  # called by the analytical and FE kernels
    callee.write_text(callee.read_text() + "\n# changed\n")
    h1 = _numba.kernel_source_hash(root)
    assert h1 != h0
    plain = root / "errors.py"  # no kernels: does not change the compiled code
    plain.write_text(plain.read_text() + "\n# changed\n")
    assert _numba.kernel_source_hash(root) == h1


def test_user_folder_gets_the_keyed_subfolder_once(tmp_path):
    """A user's NUMBA_CACHE_DIR holds the keyed subfolder; a child process that inherits the
    keyed value does not nest it again."""
    code = "import os, spinweb.core._numba; print(os.environ['NUMBA_CACHE_DIR'])"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    keyed = Path(out.stdout.strip())
    assert keyed.parent == tmp_path and keyed.name.startswith("kernels-")
    env["NUMBA_CACHE_DIR"] = str(keyed)
    again = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert Path(again.stdout.strip()) == keyed
