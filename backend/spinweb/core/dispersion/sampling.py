"""Designs on the unit hypercube: which point of ``[0, 1)^d`` each member gets.

The whole design of a study is generated at once from ``(method, members, dimensions,
seed)`` and indexed by member: cheap (a 100,000 x 32 design takes milliseconds), and member
``k``'s point is the same whether it is computed alone, in a chunk on another worker or with
all the others. Methods:

``mc``
    Plain Monte Carlo: ``numpy.random.default_rng(seed).random((N, d))``, independent
    uniform points (row ``k`` does not depend on ``N``).
``lhs``
    Latin hypercube (``scipy.stats.qmc.LatinHypercube``, ``scramble=True``): in every
    dimension each of the ``N`` strata ``[i/N, (i+1)/N)`` holds exactly one point, placed at
    random within it.
``sobol``
    Scrambled Sobol' points (``scipy.stats.qmc.Sobol``, LMS + digital shift scrambling):
    the first ``N`` points of ``2^m >= N`` drawn by ``random_base2``. Their balance
    properties hold when ``N`` is a power of 2; otherwise the study warns.
``saltelli``
    The design of Sobol' sensitivity indices (Saltelli et al. 2010): ``N = n (d + 2)``
    members with ``n`` a power of 2; from one scrambled Sobol' set of ``2 d`` dimensions,
    ``A`` (the first ``d`` columns, members ``0 .. n-1``), ``B`` (the others, members
    ``n .. 2n-1``) and for each input ``i`` the matrix ``AB_i`` = ``A`` with column ``i``
    from ``B`` (members ``(2 + i) n .. (3 + i) n - 1``).
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict

import numpy as np
from scipy.stats import qmc

from ..errors import InvalidInput

METHODS = ("mc", "lhs", "sobol", "saltelli")
_CACHE_SIZE = 4
_cache: OrderedDict[tuple[str, int, int, int], np.ndarray] = OrderedDict()
_lock = threading.Lock()


def is_power_of_two(n: int) -> bool:
    """True for 1, 2, 4, 8, ..."""
    return n >= 1 and (n & (n - 1)) == 0


def saltelli_base(members: int, dimensions: int) -> int:
    """``n`` of a Saltelli design of ``members = n (d + 2)``, or :class:`InvalidInput`."""
    per = dimensions + 2
    n = members // per
    if members % per != 0 or not is_power_of_two(n) or n < 2:
        lo = 2 ** max(1, math.floor(math.log2(max(members / per, 2))))
        raise InvalidInput(
            "members",
            f"the saltelli design of {dimensions} dispersed inputs runs n (d + 2) = {per} n "
            f"members with n a power of 2 of at least 2 (e.g. {lo * per} or {2 * lo * per})",
        )
    return n


def _generate(method: str, n: int, d: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if method == "mc":
        return rng.random((n, d))
    if method == "lhs":
        return qmc.LatinHypercube(d, scramble=True, rng=rng).random(n)
    if method == "sobol":
        m = max(0, math.ceil(math.log2(n)))
        return qmc.Sobol(d, scramble=True, rng=rng).random_base2(m)[:n]
    if method == "saltelli":
        nb = saltelli_base(n, d)
        ab = qmc.Sobol(2 * d, scramble=True, rng=rng).random_base2(int(math.log2(nb)))
        A, B = ab[:, :d], ab[:, d:]
        blocks = [A, B]
        for i in range(d):
            ABi = A.copy()
            ABi[:, i] = B[:, i]
            blocks.append(ABi)
        return np.vstack(blocks)
    raise InvalidInput("sampling", f"must be one of {', '.join(METHODS)}")


def unit_design(method: str, members: int, dimensions: int, seed: int) -> np.ndarray:
    """The ``(members, dimensions)`` design in ``[0, 1)``, read-only (cached per process)."""
    key = (method, int(members), int(dimensions), int(seed))
    with _lock:
        hit = _cache.get(key)
        if hit is not None:
            _cache.move_to_end(key)
            return hit
    u = _generate(*key)
    u.setflags(write=False)
    with _lock:
        _cache[key] = u
        while len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)
    return u


def estimation_members(method: str, members: int, dimensions: int) -> np.ndarray:
    """Indices of the members that estimate probabilities and percentiles: all of them, or
    for ``saltelli`` the ``2 n`` of ``A`` and ``B`` (the ``AB_i`` rows repeat their columns)."""
    if method == "saltelli":
        return np.arange(2 * saltelli_base(members, dimensions))
    return np.arange(members)
