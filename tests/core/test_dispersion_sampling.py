"""Dispersion sampling: the drawn members follow their distributions (moments, bounds, the
whole CDF), Latin hypercube and Sobol' designs keep their stratification, and the same seed
gives the same members, member k alone included."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats
from scipy.stats import qmc

from spinweb.core.dispersion import Study
from spinweb.core.dispersion import sampling as S

PI_10 = math.pi / 10.0
N = 4000


def base(arm_model: str = "lagrange") -> dict:
    """The paper's droop case (Fig. 10) with the arm model named."""
    return {
        "system": {
            "hub_mass": 100.0,
            "hub_radius": 6.3,
            "web_side": 100.0,
            "web_mass": 122.0,
            "corner_mass": 1.0,
            "arms": 4,
            "arm_model": arm_model,
        },
        "control": {"law": "droop", "torque_max": 126.0, "omega_max": PI_10},
        "simulation": {"t_end": 300.0},
    }


DISPERSED = [
    # a one-sided cut near the mean: the draws' mean and std are not the parent's
    {
        "path": "system.hub_mass",
        "distribution": "truncated_normal",
        "mean": 100.0,
        "std": 2.0,
        "lower": 97.0,
    },
    {"path": "system.corner_mass", "distribution": "uniform", "lower": 0.9, "upper": 1.1},
    {"path": "control.torque_max", "distribution": "lognormal", "mean": 126.0, "sigma": 0.1},
    {
        "path": "system.web_mass",
        "distribution": "discrete",
        "values": [118, 122, 126],
        "weights": [1, 2, 1],
    },
    {"path": "flywheel.omega_0", "distribution": "normal", "mean": -50.0, "std": 5.0},
    {
        "path": "control.omega_max",
        "distribution": "truncated_normal",
        "mean": PI_10,
        "std": 0.01,
        "lower": 0.3,
        "upper": 0.33,
    },
]


def study(sampling: str = "mc", members: int = N, seed: int = 11, dispersed=None) -> Study:
    b = base()
    b["flywheel"] = {"inertia": 6.26}
    return Study.from_dict(
        {
            "base": b,
            "dispersed": dispersed or DISPERSED,
            "members": members,
            "seed": seed,
            "sampling": sampling,
        }
    )


@pytest.mark.parametrize("sampling", ["mc", "lhs", "sobol"])
def test_draws_follow_their_distributions(sampling):
    """Mean within 4 standard errors, std within 4 standard errors of the sample std,
    every draw inside the support, and a Kolmogorov-Smirnov test against scipy's CDF."""
    n = 4096 if sampling == "sobol" else N
    st = study(sampling, members=n)
    X = st.design
    assert X.shape == (n, len(DISPERSED))
    for j, d in enumerate(st.dispersed):
        x = X[:, j]
        dist = d.distribution
        mu, sd = dist.mean(), dist.std()
        # standard errors of the mean and of the standard deviation (from the 4th moment)
        if dist.kind == "discrete":
            v = np.array(dist.params["values"], float)
            w = np.array(dist.params["weights"], float)
            w /= w.sum()
            m4 = float(np.sum(w * (v - mu) ** 4))
        else:
            m4 = float(dist.frozen().expect(lambda t, mu=mu: (t - mu) ** 4))
        se_mean = sd / math.sqrt(n)
        se_std = math.sqrt(max(m4 - sd**4, 0.0) / n) / (2.0 * sd)
        assert abs(x.mean() - mu) < 4.0 * se_mean, (d.path, x.mean(), mu)
        assert abs(x.std(ddof=1) - sd) < 4.0 * se_std, (d.path, x.std(ddof=1), sd)
        sup = dist.support()
        assert np.all(x >= sup.lower) and np.all(x <= sup.upper), d.path
        if dist.kind == "lognormal":
            assert np.all(x > 0.0)
        if dist.kind == "discrete":
            vals, counts = np.unique(x, return_counts=True)
            assert list(vals) == [118.0, 122.0, 126.0]
            share = counts / n
            for s_, p in zip(share, [0.25, 0.5, 0.25], strict=True):
                assert abs(s_ - p) < 4.0 * math.sqrt(p * (1 - p) / n)
        else:
            assert stats.kstest(x, dist.frozen().cdf).pvalue > 1e-3, d.path
    # the lognormal's mean was given: its median follows as mean exp(-sigma^2/2)
    ln = st.dispersed[2].distribution
    assert ln.params["median"] == pytest.approx(126.0 * math.exp(-0.005), rel=1e-15)
    assert ln.mean() == pytest.approx(126.0, rel=1e-12)


def test_truncated_normal_draws_reach_both_cuts_and_no_further():
    st = study("lhs")
    x = st.design[:, 5]
    assert x.min() >= 0.3 and x.max() <= 0.33
    assert x.min() < 0.3 + 0.002 and x.max() > 0.33 - 0.002  # the draws fill the cut range


def test_latin_hypercube_hits_every_stratum_once_per_dimension():
    n = 500
    st = study("lhs", members=n)
    u = S.unit_design("lhs", n, st.dimensions, st.seed)
    for j in range(st.dimensions):
        assert sorted(np.floor(u[:, j] * n).astype(int)) == list(range(n))
    # and so the drawn values: each of the n equal-probability strata of every continuous
    # input holds exactly one member
    for j, d in enumerate(st.dispersed):
        if d.distribution.kind == "discrete":
            continue
        cdf = d.distribution.frozen().cdf(st.design[:, j])
        assert sorted(np.minimum(np.floor(cdf * n), n - 1).astype(int)) == list(range(n))


def test_sobol_points_are_a_balanced_net_and_beat_monte_carlo():
    m = 10
    n = 2**m
    u = S.unit_design("sobol", n, 3, 5)
    # 1-D projections: each of the 2^m intervals holds one point
    for j in range(3):
        assert sorted(np.floor(u[:, j] * n).astype(int)) == list(range(n))
    # dimensions 1 and 2 of Sobol' points form a (0, m, 2)-net: every elementary box of
    # volume 2^-m (2^a x 2^(m-a) cells) holds exactly one point
    for a in range(m + 1):
        i = np.floor(u[:, 0] * 2**a).astype(int)
        k = np.floor(u[:, 1] * 2 ** (m - a)).astype(int)
        assert len(set(zip(i.tolist(), k.tolist(), strict=True))) == n
    mc = S.unit_design("mc", n, 3, 5)
    lhs = S.unit_design("lhs", n, 3, 5)
    d_sobol, d_lhs, d_mc = (qmc.discrepancy(x) for x in (u, lhs, mc))
    assert d_sobol < d_lhs < d_mc
    assert d_sobol < 0.1 * d_mc


def test_sobol_not_a_power_of_two_warns_and_is_a_prefix():
    st = study("sobol", members=1000)
    assert any("power of 2" in w for w in st.warnings)
    assert np.array_equal(
        S.unit_design("sobol", 1000, 6, 11), S.unit_design("sobol", 1024, 6, 11)[:1000]
    )
    assert not study("sobol", members=1024).warnings


@pytest.mark.parametrize("sampling", ["mc", "lhs", "sobol", "saltelli"])
def test_same_seed_same_members_and_member_k_alone(sampling):
    n = 8 * (len(DISPERSED) + 2) if sampling == "saltelli" else 300
    a = study(sampling, members=n)
    S._cache.clear()  # a fresh process: nothing cached
    b = study(sampling, members=n)
    assert a is not b and a.design is not b.design
    assert np.array_equal(a.design, b.design)
    S._cache.clear()
    c = study(sampling, members=n)
    for k in (0, 7, n - 1):
        assert c.member_inputs(k) == {
            p: float(v) for p, v in zip(a.paths, a.design[k], strict=True)
        }
        req = c.member_request(k)
        assert req["system"]["hub_mass"] == a.design[k, 0]
        assert req["flywheel"]["omega_0"] == a.design[k, 4]
        assert req["simulation"] == {"t_end": 300.0}  # the rest of the base untouched
    other = study(sampling, members=n, seed=12)
    assert not np.array_equal(other.design, a.design)


def test_monte_carlo_member_k_does_not_depend_on_the_member_count():
    assert np.array_equal(study("mc", members=50).design, study("mc", members=200).design[:50])


def test_saltelli_design_layout():
    d = len(DISPERSED)
    nb = 16
    st = study("saltelli", members=nb * (d + 2))
    u = S.unit_design("saltelli", st.members, d, st.seed)
    A, B = u[:nb], u[nb : 2 * nb]
    for i in range(d):
        ABi = u[(2 + i) * nb : (3 + i) * nb]
        expect = A.copy()
        expect[:, i] = B[:, i]
        assert np.array_equal(ABi, expect)
    # A and B are the two halves of one scrambled Sobol' set in 2 d dimensions: balanced
    for col in np.hstack([A, B]).T:
        assert sorted(np.floor(col * nb).astype(int)) == list(range(nb))
    assert list(st.estimation_members) == list(range(2 * nb))


def test_discrete_values_are_drawn_in_their_weights_whatever_the_order_given():
    a = study(
        dispersed=[
            {
                "path": "system.web_mass",
                "distribution": "discrete",
                "values": [126, 118, 122],
                "weights": [1, 1, 2],
            }
        ]
    )
    b = study(
        dispersed=[
            {
                "path": "system.web_mass",
                "distribution": "discrete",
                "values": [118, 122, 126],
                "weights": [1, 2, 1],
            }
        ]
    )
    assert np.array_equal(a.design, b.design)
    ppf = a.dispersed[0].distribution.ppf
    assert list(ppf([0.0, 0.2499, 0.25, 0.7499, 0.75, 1.0])) == [118, 118, 122, 122, 126, 126]
