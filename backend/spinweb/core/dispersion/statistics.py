"""Aggregate statistics of a study's members: pure functions of arrays.

* :func:`clopper_pearson`, :func:`wilson` -- two-sided binomial confidence intervals of a
  success probability (exact Clopper-Pearson from ``scipy.stats.beta``; Wilson's score).
* :func:`describe` -- count, missing, mean, std, min, 5/50/95th percentiles and max of a
  figure (``numpy.percentile``, linear interpolation between order statistics, Hyndman and
  Fan's type 7); missing values (NaN) are left out and counted.
* :func:`spearman` -- Spearman's rank correlation of a figure with each input
  (``scipy.stats.spearmanr``; its two-sided p-value from the t distribution with n - 2
  degrees of freedom), over the members that have the figure.
* :func:`sobol_indices` -- first-order (Saltelli et al. 2010) and total (Jansen 1999)
  Sobol' indices from the ``A``, ``B``, ``AB_i`` outputs of a Saltelli design, with
  percentile bootstrap intervals (members resampled in pairs across the matrices).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import stats

PERCENTILES = (5.0, 50.0, 95.0)
BOOTSTRAP_RESAMPLES = 1000


def clopper_pearson(k: int, n: int, confidence: float) -> tuple[float, float]:
    """Exact (Clopper-Pearson) interval of a binomial proportion ``k / n``."""
    if n <= 0:
        return (0.0, 1.0)
    a = 1.0 - confidence
    lo = 0.0 if k == 0 else float(stats.beta.ppf(a / 2.0, k, n - k + 1))
    hi = 1.0 if k == n else float(stats.beta.ppf(1.0 - a / 2.0, k + 1, n - k))
    return (lo, hi)


def wilson(k: int, n: int, confidence: float) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k / n``."""
    if n <= 0:
        return (0.0, 1.0)
    z = float(stats.norm.ppf(0.5 + confidence / 2.0))
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2.0 * n)) / den
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def probability(k: int, n: int, confidence: float) -> dict[str, Any]:
    """Success probability ``k / n`` with both intervals."""
    return {
        "estimate": k / n if n else None,
        "successes": int(k),
        "members": int(n),
        "confidence": confidence,
        "interval": list(clopper_pearson(k, n, confidence)),
        "interval_method": "clopper-pearson",
        "wilson": list(wilson(k, n, confidence)),
    }


def _f(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def describe(values: np.ndarray) -> dict[str, Any]:
    """Count, missing, mean, std (ddof 1), min, p5, p50, p95, max of the finite values."""
    x = np.asarray(values, dtype=float)
    ok = x[np.isfinite(x)]
    out: dict[str, Any] = {"n": int(ok.size), "missing": int(x.size - ok.size)}
    if ok.size == 0:
        out.update({"mean": None, "std": None, "min": None, "max": None})
        out.update({f"p{int(q)}": None for q in PERCENTILES})
        return out
    pct = np.percentile(ok, PERCENTILES)
    out["mean"] = float(ok.mean())
    out["std"] = float(ok.std(ddof=1)) if ok.size > 1 else None
    out["min"] = float(ok.min())
    for q, v in zip(PERCENTILES, pct, strict=True):
        out[f"p{int(q)}"] = float(v)
    out["max"] = float(ok.max())
    return out


def spearman(x: np.ndarray, y: np.ndarray) -> list[dict[str, Any]]:
    """Spearman's rho and p-value of ``y`` (n,) with each column of ``x`` (n, d), over the
    rows where ``y`` is finite; ``None`` where a column or ``y`` is constant or n < 3."""
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(y)
    out: list[dict[str, Any]] = []
    for j in range(x.shape[1]):
        xj, yj = x[ok, j], y[ok]
        n = int(yj.size)
        if n < 3 or np.ptp(xj) == 0.0 or np.ptp(yj) == 0.0:
            out.append({"rho": None, "p_value": None, "n": n})
            continue
        res = stats.spearmanr(xj, yj)
        out.append({"rho": _f(float(res.statistic)), "p_value": _f(float(res.pvalue)), "n": n})
    return out


def saltelli_estimates(
    f_A: np.ndarray, f_B: np.ndarray, f_AB: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """First-order and total indices (each (d,)) and the variance, from ``f_A``, ``f_B``
    (n,) and ``f_AB`` (d, n); the outputs are centred on the mean of ``A`` and ``B``."""
    m = float(np.mean(np.concatenate([f_A, f_B])))
    a, b, ab = f_A - m, f_B - m, f_AB - m
    var = float(np.var(np.concatenate([a, b])))
    if not var > 0.0:
        nan = np.full(f_AB.shape[0], np.nan)
        return nan, nan, var
    first = np.mean(b * (ab - a), axis=-1) / var  # Saltelli et al. 2010, Table 2 (b)
    total = 0.5 * np.mean((a - ab) ** 2, axis=-1) / var  # Jansen 1999, Table 2 (f)
    return first, total, var


def sobol_indices(
    f_A: np.ndarray,
    f_B: np.ndarray,
    f_AB: np.ndarray,
    rng: np.random.Generator,
    confidence: float,
    resamples: int = BOOTSTRAP_RESAMPLES,
) -> dict[str, Any]:
    """Sobol' indices with percentile bootstrap intervals; ``None`` for a constant output."""
    first, total, var = saltelli_estimates(f_A, f_B, f_AB)
    d, n = f_AB.shape
    if not var > 0.0:
        return {"first_order": [None] * d, "total_order": [None] * d, "variance": var}
    boot_s = np.empty((resamples, d))
    boot_t = np.empty((resamples, d))
    for r in range(resamples):
        idx = rng.integers(0, n, n)
        s, t, _ = saltelli_estimates(f_A[idx], f_B[idx], f_AB[:, idx])
        boot_s[r], boot_t[r] = s, t
    q = 100.0 * np.array([(1.0 - confidence) / 2.0, (1.0 + confidence) / 2.0])

    def ci(b: np.ndarray) -> list[list[float | None]]:
        out: list[list[float | None]] = []
        for j in range(d):
            col = b[:, j][np.isfinite(b[:, j])]
            if col.size < resamples // 2:
                out.append([None, None])
            else:
                lo, hi = np.percentile(col, q)
                out.append([float(lo), float(hi)])
        return out

    return {
        "first_order": [_f(v) for v in first],
        "first_order_interval": ci(boot_s),
        "total_order": [_f(v) for v in total],
        "total_order_interval": ci(boot_t),
        "variance": var,
    }
