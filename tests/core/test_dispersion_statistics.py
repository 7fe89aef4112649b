"""Aggregate statistics of a dispersion study against independent implementations and exact
answers: binomial intervals (scipy's binomtest), Sobol' indices (exact values of an additive
model and of the Ishigami function; scipy's sobol_indices on the same outputs), rank
correlations and percentiles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from spinweb.core.dispersion import sampling as S
from spinweb.core.dispersion import statistics as ST


@pytest.mark.parametrize(("k", "n"), [(0, 10), (1, 10), (7, 10), (10, 10), (655, 1000)])
@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
def test_binomial_intervals_match_scipy(k, n, confidence):
    ref = stats.binomtest(k, n)
    lo, hi = ST.clopper_pearson(k, n, confidence)
    e = ref.proportion_ci(confidence_level=confidence, method="exact")
    assert (lo, hi) == pytest.approx((e.low, e.high), abs=1e-12)
    lo, hi = ST.wilson(k, n, confidence)
    w = ref.proportion_ci(confidence_level=confidence, method="wilson")
    assert (lo, hi) == pytest.approx((w.low, w.high), abs=1e-12)


def test_clopper_pearson_closed_forms_at_the_ends():
    # k = 0: upper = 1 - (alpha/2)^(1/n); k = n: lower = (alpha/2)^(1/n)
    assert ST.clopper_pearson(0, 20, 0.95) == pytest.approx((0.0, 1 - 0.025 ** (1 / 20)))
    assert ST.clopper_pearson(20, 20, 0.95) == pytest.approx((0.025 ** (1 / 20), 1.0))
    p = ST.probability(3, 4, 0.95)
    assert p["estimate"] == 0.75 and p["interval_method"] == "clopper-pearson"


def test_describe_leaves_missing_values_out_and_counts_them():
    x = np.array([np.nan, 3.0, 1.0, 2.0, np.nan, 4.0])
    d = ST.describe(x)
    assert d["n"] == 4 and d["missing"] == 2
    assert d["p50"] == 2.5 and d["min"] == 1.0 and d["max"] == 4.0
    assert d["p5"] == pytest.approx(np.percentile([1, 2, 3, 4], 5))
    assert d["std"] == pytest.approx(np.std([1, 2, 3, 4], ddof=1))
    assert ST.describe(np.array([np.nan]))["p95"] is None


def test_spearman_sees_a_monotone_dependence_and_no_dependence():
    rng = np.random.default_rng(0)
    x = rng.random((500, 3))
    y = np.exp(5 * x[:, 0]) + 0.01 * x[:, 1]
    r = ST.spearman(x, y)
    assert r[0]["rho"] > 0.99 and r[0]["p_value"] < 1e-100
    assert abs(r[2]["rho"]) < 4 / math.sqrt(500) and r[2]["p_value"] > 1e-3
    y[::2] = np.nan  # members without the figure are left out
    r = ST.spearman(x, y)
    assert r[0]["n"] == 250
    assert ST.spearman(np.ones((10, 1)), np.arange(10.0))[0]["rho"] is None  # constant input


def _saltelli_outputs(f, d: int, n: int, seed: int = 3):
    u = S.unit_design("saltelli", n * (d + 2), d, seed)
    y = f(u)
    return y[:n], y[n : 2 * n], y[2 * n :].reshape(d, n)


def test_sobol_indices_of_an_additive_model_are_exact_in_the_limit():
    """Y = sum a_i X_i, X_i ~ U(0, 1): S_i = T_i = a_i^2 / sum a_j^2."""
    a = np.array([1.0, 2.0, 0.5, 0.0])
    f_A, f_B, f_AB = _saltelli_outputs(lambda u: u @ a, 4, 2**12)
    res = ST.sobol_indices(f_A, f_B, f_AB, np.random.default_rng(1), 0.95, resamples=300)
    exact = a**2 / np.sum(a**2)
    assert res["first_order"] == pytest.approx(exact, abs=0.01)
    assert res["total_order"] == pytest.approx(exact, abs=0.01)
    for j in range(4):
        lo, hi = res["first_order_interval"][j]
        assert lo - 1e-3 <= exact[j] <= hi + 1e-3


def test_sobol_indices_of_the_ishigami_function():
    """Ishigami (a = 7, b = 0.1) on [-pi, pi]^3: S = (0.3139, 0.4424, 0),
    T = (0.5576, 0.4424, 0.2437) (Saltelli et al., Global Sensitivity Analysis, 2008)."""

    def ishigami(u):
        x = (2 * u - 1) * np.pi
        return np.sin(x[:, 0]) + 7 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])

    f_A, f_B, f_AB = _saltelli_outputs(ishigami, 3, 2**13)
    res = ST.sobol_indices(f_A, f_B, f_AB, np.random.default_rng(2), 0.95, resamples=300)
    assert res["first_order"] == pytest.approx([0.3139, 0.4424, 0.0], abs=0.02)
    assert res["total_order"] == pytest.approx([0.5576, 0.4424, 0.2437], abs=0.02)
    # scipy's implementation on the same outputs gives the same estimates
    ref = stats.sobol_indices(
        func={"f_A": f_A[None], "f_B": f_B[None], "f_AB": f_AB[:, None]}, n=f_A.size
    )
    assert res["first_order"] == pytest.approx(ref.first_order, abs=1e-12)
    assert res["total_order"] == pytest.approx(ref.total_order, abs=1e-12)


def test_sobol_indices_of_a_constant_output_are_none():
    z = np.zeros(8)
    res = ST.sobol_indices(z, z, np.zeros((2, 8)), np.random.default_rng(0), 0.95)
    assert res["first_order"] == [None, None]
