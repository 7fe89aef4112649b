"""A dispersion study: its definition, its members, the aggregate, and a one-process run.

The three steps are separate so that members can run anywhere:

1. :meth:`Study.from_dict` validates the definition. Member ``k``'s inputs
   (:meth:`Study.member_inputs`) depend only on the definition (seed, members, sampling,
   the distributions), never on which process asks or in which order.
2. :func:`evaluate_members` runs any subset of members (a chunk) and returns their
   :class:`~spinweb.core.dispersion.members.Member` records (JSON-ready).
3. :func:`aggregate` turns the list of every member, each exactly once, in any order, into
   the :class:`~spinweb.core.dispersion.results.DispersionResult`: a pure function of the
   definition and that list (the Sobol' bootstrap is seeded by the study's seed).

:func:`run_study` does all three in one process (threads optional): the reference for a
fan-out over a job queue, which must give the same aggregate.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..errors import InvalidInput, finite
from . import sampling as S
from . import statistics as ST
from .criteria import CRITERIA, Criteria
from .distributions import Distribution, check_within, parse
from .fields import KINDS, FieldLimits, field_limits, get_path, with_values
from .members import FIGURES, RUNNERS, Cancel, Member, Runner, analytical_inputs, fe_inputs
from .results import DispersionResult

MAX_MEMBERS = 100_000  # hard limit of the core; the service's settings can only lower it
MAX_DISPERSED = 32
MAX_SEED = 2**53 - 1  # seeds stay exact in JSON clients that hold numbers as doubles
DEFAULT_MEMBERS = {"analytical": 1000, "fe": 16}
DEFAULT_SAMPLING = "mc"
DEFAULT_SEED = 0
DEFAULT_CONFIDENCE = 0.95
_KEYS = {"kind", "base", "dispersed", "members", "seed", "sampling", "criteria", "confidence"}

Progress = Callable[[int, int], None]
Limits = Mapping[str, FieldLimits | tuple[float, bool, float, bool]]


@dataclass(frozen=True)
class DispersedInput:
    """One dispersed field: its path, distribution, unit and (effective) limits."""

    path: str
    distribution: Distribution
    unit: str
    limits: FieldLimits

    def as_dict(self) -> dict[str, Any]:
        """The request item (JSON-ready), defaults filled in."""
        return {"path": self.path, **self.distribution.as_dict()}


def _integer(where: str, value: object, lo: int, hi: int, rule: str | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidInput(where, "must be an integer")
    if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
        raise InvalidInput(where, "must be an integer")
    if not lo <= value <= hi:
        raise InvalidInput(where, rule or f"must be between {lo} and {hi}")
    return int(value)


def _validate_base(kind: str, base: Mapping[str, Any], prefix: str = "base") -> None:
    try:
        if kind == "analytical":
            analytical_inputs(base)
        else:
            fe_inputs(base)
    except InvalidInput as exc:
        raise InvalidInput(f"{prefix}.{exc.field}", exc.rule) from exc


def _end_params(dist: Distribution) -> list[tuple[str, float]]:
    """(field of the item, value) at each finite end of the distribution's support."""
    if dist.kind in ("uniform", "truncated_normal"):
        out = []
        for key in ("lower", "upper"):
            v = dist.params[key]
            if math.isfinite(v):
                out.append((key, v))
        return out
    if dist.kind == "discrete":
        vals = dist.params["values"]
        return [("values", vals[0]), ("values", vals[-1])]
    return []


@dataclass(frozen=True)
class Study:
    """A validated dispersion study (build it with :meth:`from_dict`)."""

    kind: str
    base: dict[str, Any]
    dispersed: tuple[DispersedInput, ...]
    members: int
    seed: int
    sampling: str
    criteria: Criteria
    confidence: float = DEFAULT_CONFIDENCE
    warnings: tuple[str, ...] = field(default=(), compare=False)

    @classmethod
    def from_dict(
        cls,
        data: Mapping[str, Any],
        *,
        limits: Limits | None = None,
        max_members: int | None = None,
        limit_name: str = "max_members",
    ) -> Study:
        """Validate a study request; :class:`InvalidInput` names the field inside it
        (``"dispersed[2].std"``, ``"base.system.hub_mass"``, ``"members"``).

        ``limits`` (path -> limits, e.g. from the REST models) tighten the core's own;
        ``max_members`` (named ``limit_name`` in the error) tightens :data:`MAX_MEMBERS`.
        """
        if not isinstance(data, Mapping):
            raise InvalidInput("study", "must be an object")
        for key in data:
            if key not in _KEYS:
                raise InvalidInput(str(key), "is not a known field of a dispersion study")
        kind = data.get("kind", "analytical")
        if kind not in KINDS:
            raise InvalidInput("kind", f"must be one of {', '.join(KINDS)}")
        base = data.get("base")
        if not isinstance(base, Mapping):
            raise InvalidInput("base", "is required: the request of one run (an object)")
        base = _json_copy(base)
        _validate_base(kind, base)

        # members, seed, sampling
        hard = MAX_MEMBERS if max_members is None else min(int(max_members), MAX_MEMBERS)
        name = limit_name if hard < MAX_MEMBERS else "the most a study may have"
        members = _integer(
            "members",
            data.get("members", min(DEFAULT_MEMBERS[kind], hard)),
            1,
            hard,
            f"must be between 1 and {hard} ({name})",
        )
        seed = _integer("seed", data.get("seed", DEFAULT_SEED), 0, MAX_SEED)
        method = data.get("sampling", DEFAULT_SAMPLING)
        if method not in S.METHODS:
            raise InvalidInput("sampling", f"must be one of {', '.join(S.METHODS)}")
        confidence = finite("confidence", data.get("confidence", DEFAULT_CONFIDENCE))
        if not 0.5 <= confidence <= 0.9999:
            raise InvalidInput("confidence", "must be between 0.5 and 0.9999")

        # the dispersed inputs
        items = data.get("dispersed")
        if not isinstance(items, list | tuple) or not items:
            raise InvalidInput("dispersed", "must list at least one dispersed input")
        if len(items) > MAX_DISPERSED:
            raise InvalidInput("dispersed", f"must list at most {MAX_DISPERSED} inputs")
        dispersed: list[DispersedInput] = []
        seen: dict[str, int] = {}
        for i, item in enumerate(items):
            where = f"dispersed[{i}]"
            if not isinstance(item, Mapping):
                raise InvalidInput(where, "must be an object with path and distribution")
            path = item.get("path")
            spec = field_limits(kind, base, path, f"{where}.path", limits)
            assert isinstance(path, str)
            if path in seen:
                raise InvalidInput(
                    f"{where}.path", f"{path} is dispersed twice (also dispersed[{seen[path]}])"
                )
            seen[path] = i
            dist = parse(item, where, get_path(base, path))
            check_within(dist, spec.limits, path, where, item)
            # the request at each finite end of the support must be valid on its own
            for key, value in _end_params(dist):
                try:
                    _validate_base(kind, with_values(base, {path: value}), "base")
                except InvalidInput as exc:
                    at = f"{where}.{key}"
                    if key == "values":
                        raw = list(item.get("values") or [])
                        j = next((j for j, v in enumerate(raw) if float(v) == value), 0)
                        at = f"{where}.values[{j}]"
                    raise InvalidInput(
                        at, f"{path} = {value:g} makes the request invalid: {exc.field}: {exc.rule}"
                    ) from exc
            # and at its median (this catches what an unbounded one would break everywhere,
            # e.g. a flywheel rate without the flywheel's inertia)
            mid = float(dist.ppf([0.5])[0])
            try:
                _validate_base(kind, with_values(base, {path: mid}), "base")
            except InvalidInput as exc:
                raise InvalidInput(
                    f"{where}.path",
                    f"{path} = {mid:g} (the median) makes the request invalid: "
                    f"{exc.field}: {exc.rule}",
                ) from exc
            dispersed.append(DispersedInput(path, dist, spec.unit, spec.limits))

        notes: list[str] = []
        d = len(dispersed)
        if method == "saltelli":
            S.saltelli_base(members, d)
        if method == "sobol" and not S.is_power_of_two(members):
            notes.append(
                f"sobol sampling with {members} members: the balance properties of Sobol' "
                "points hold for a power of 2 (e.g. "
                f"{2 ** math.floor(math.log2(members))} or {2 ** math.ceil(math.log2(members))})"
            )
        criteria = Criteria.from_dict(data.get("criteria"), kind, "criteria")
        if kind == "fe" and criteria.deployed_by is not None:
            t_end = fe_inputs(base).t_end
            if criteria.deployed_by > t_end:
                raise InvalidInput(
                    "criteria.deployed_by",
                    f"must be at most the FE run's simulation.t_end ({t_end:g} s)",
                )
        return cls(
            kind=kind,
            base=base,
            dispersed=tuple(dispersed),
            members=members,
            seed=seed,
            sampling=method,
            criteria=criteria,
            confidence=confidence,
            warnings=tuple(notes),
        )

    @classmethod
    def coerce(cls, study: Study | Mapping[str, Any]) -> Study:
        """``study`` itself when already validated, else :meth:`from_dict`."""
        return study if isinstance(study, Study) else cls.from_dict(study)

    # --- members ------------------------------------------------------------------------
    @property
    def dimensions(self) -> int:
        """Number of dispersed inputs."""
        return len(self.dispersed)

    @property
    def paths(self) -> list[str]:
        """The dispersed field paths, in order."""
        return [d.path for d in self.dispersed]

    @cached_property
    def design(self) -> np.ndarray:
        """The drawn inputs of every member, ``(members, dimensions)`` [SI], read-only."""
        u = S.unit_design(self.sampling, self.members, self.dimensions, self.seed)
        x = np.empty_like(u)
        for j, d in enumerate(self.dispersed):
            x[:, j] = d.distribution.ppf(u[:, j])
        x.setflags(write=False)
        return x

    def member_inputs(self, k: int) -> dict[str, float]:
        """Member ``k``'s drawn inputs, path -> value [SI]."""
        if not 0 <= k < self.members:
            raise IndexError(f"member {k} of a study of {self.members}")
        row = self.design[k]
        return {p: float(v) for p, v in zip(self.paths, row, strict=True)}

    def member_request(self, k: int) -> dict[str, Any]:
        """Member ``k``'s request: the base with its drawn inputs set."""
        return with_values(self.base, self.member_inputs(k))

    @property
    def estimation_members(self) -> np.ndarray:
        """Indices of the members that estimate the probability, percentiles and rank
        correlations (all; saltelli: ``A`` and ``B``)."""
        return S.estimation_members(self.sampling, self.members, self.dimensions)

    def chunks(self, size: int) -> list[range]:
        """The members in consecutive chunks of at most ``size`` (for a fan-out)."""
        size = max(1, int(size))
        return [range(a, min(a + size, self.members)) for a in range(0, self.members, size)]

    def as_dict(self) -> dict[str, Any]:
        """The definition as a request (JSON-ready), defaults filled in."""
        return {
            "kind": self.kind,
            "base": _json_copy(self.base),
            "dispersed": [d.as_dict() for d in self.dispersed],
            "members": self.members,
            "seed": self.seed,
            "sampling": self.sampling,
            "criteria": self.criteria.as_dict(),
            "confidence": self.confidence,
        }


def _json_copy(obj: Mapping[str, Any]) -> dict[str, Any]:
    import copy

    return copy.deepcopy(dict(obj))


# ---- running members ------------------------------------------------------------------------


def evaluate_member(
    study: Study, k: int, runner: Runner | None = None, cancel: Cancel | None = None
) -> Member:
    """Run and judge member ``k``. A drawn request the model refuses is the member's
    outcome ``invalid_input`` (naming the field), not an error of the study."""
    run = runner or RUNNERS[study.kind]
    inputs = study.member_inputs(k)
    try:
        out = run(with_values(study.base, inputs), study.criteria, cancel)
    except InvalidInput as exc:
        figures: dict[str, float | None] = dict.fromkeys(FIGURES[study.kind])
        return Member(k, inputs, "invalid_input", figures, f"{exc.field}: {exc.rule}")
    return Member(k, inputs, out.failed, dict(out.figures), out.message)


def evaluate_members(
    study: Study,
    indices: Iterable[int],
    runner: Runner | None = None,
    cancel: Cancel | None = None,
) -> list[Member]:
    """Members ``indices`` (a chunk), in order. Raises ``InterruptedError`` on cancel."""
    out = []
    for k in indices:
        if cancel is not None and cancel():
            raise InterruptedError("the study was cancelled")
        out.append(evaluate_member(study, k, runner, cancel))
    return out


def run_study(
    study: Study | Mapping[str, Any],
    runner: Runner | None = None,
    workers: int | None = 1,
    progress: Progress | None = None,
    cancel: Cancel | None = None,
    chunk: int | None = None,
) -> DispersionResult:
    """Run every member in this process and aggregate them.

    ``workers`` threads run chunks of members at once (the compiled kernels release the
    GIL; ``None``: the machine's cores); the result does not depend on it.
    ``progress(done, total)`` after each chunk; ``cancel()`` is polled between members
    and stops the study with ``InterruptedError``.
    """
    st = Study.coerce(study)
    n = st.members
    threads = max(1, min(n, workers if workers is not None else (os.cpu_count() or 1)))
    size = chunk or max(1, min(256, n // (8 * threads) or 1))
    parts = st.chunks(size)
    stop = threading.Event()
    lock = threading.Lock()
    done = 0
    results: list[list[Member]] = [[] for _ in parts]

    def is_cancelled() -> bool:
        if cancel is not None and cancel():
            stop.set()
        return stop.is_set()

    def work(i: int) -> None:
        nonlocal done
        results[i] = evaluate_members(st, parts[i], runner, is_cancelled)
        with lock:
            done += len(parts[i])
            if progress is not None:
                progress(done, n)

    # the first member alone compiles (or loads) the kernels before the threads start
    first = evaluate_members(st, range(0, 1), runner, is_cancelled)
    parts[0] = range(1, parts[0].stop)
    with lock:
        done = 1
    if threads == 1:
        for i in range(len(parts)):
            work(i)
    else:
        with ThreadPoolExecutor(max_workers=threads) as pool:
            futures = [pool.submit(work, i) for i in range(len(parts))]
            try:
                for f in futures:
                    f.result()
            except BaseException:
                stop.set()
                raise
    members = first + [m for part in results for m in part]
    return aggregate(st, members)


# ---- the aggregate ------------------------------------------------------------------------


def _check_members(study: Study, members: Sequence[Member]) -> list[Member]:
    by_index: dict[int, Member] = {}
    dup: list[int] = []
    for m in members:
        if m.index in by_index:
            dup.append(m.index)
        by_index[m.index] = m
    missing = [k for k in range(study.members) if k not in by_index]
    extra = sorted(k for k in by_index if not 0 <= k < study.members)
    if dup or missing or extra:
        raise ValueError(
            "aggregate needs every member exactly once: "
            f"missing {missing[:10]}{'...' if len(missing) > 10 else ''}, "
            f"duplicated {sorted(set(dup))[:10]}, out of range {extra[:10]}"
        )
    ordered = [by_index[k] for k in range(study.members)]
    X = study.design
    for m in ordered:
        row = [m.inputs.get(p) for p in study.paths]
        if row != [float(v) for v in X[m.index]]:
            raise ValueError(
                f"member {m.index}'s inputs are not the study's draw for it (another study?)"
            )
    return ordered


def aggregate(study: Study, members: Sequence[Member | Mapping[str, Any]]) -> DispersionResult:
    """The result of a study from every member's record, each exactly once, in any order.

    A pure function of ``study`` and ``members``: the same list gives the same result,
    however it was computed (one process, threads, workers of a queue).
    """
    recs = [m if isinstance(m, Member) else Member.from_dict(m) for m in members]
    ordered = _check_members(study, recs)
    figures = list(FIGURES[study.kind])
    est = study.estimation_members
    used = [ordered[k] for k in est]
    X = study.design[est]
    ok = np.array([m.success for m in used], dtype=bool)
    k_succ = int(ok.sum())
    n_est = len(used)
    prob = ST.probability(k_succ, n_est, study.confidence)
    failures = {c: 0 for c in CRITERIA}
    for m in used:
        if m.failed is not None:
            failures[m.failed] = failures.get(m.failed, 0) + 1

    def column(ms: Sequence[Member], f: str) -> np.ndarray:
        vals = [m.figures.get(f) for m in ms]
        return np.array([np.nan if v is None else float(v) for v in vals], float)

    Y = {f: column(used, f) for f in figures}
    statistics = {f: ST.describe(Y[f]) for f in figures}
    statistics_success = {f: ST.describe(Y[f][ok]) for f in figures}

    outputs = {"success": ok.astype(float), **Y}
    spear = {name: ST.spearman(X, y) for name, y in outputs.items()}
    sens: dict[str, Any] = {"inputs": study.paths, "spearman": spear}
    sobol: dict[str, Any] | None = None
    note = ""
    if study.sampling == "saltelli":
        nb = S.saltelli_base(study.members, study.dimensions)
        rng = np.random.default_rng(np.random.SeedSequence([study.seed, 0x5B01]))
        sobol = {}
        full = {"success": np.array([m.success for m in ordered], float)}
        full.update({f: column(ordered, f) for f in figures})
        skipped = []
        for name, y in full.items():
            if not np.isfinite(y).all():
                sobol[name] = None
                skipped.append(name)
                continue
            f_A, f_B = y[:nb], y[nb : 2 * nb]
            f_AB = y[2 * nb :].reshape(study.dimensions, nb)
            sobol[name] = ST.sobol_indices(f_A, f_B, f_AB, rng, study.confidence)
        if skipped:
            note = (
                f"no Sobol' indices of {', '.join(skipped)}: some members lack the figure "
                "(e.g. not deployed), and the estimators need it for every member"
            )
    else:
        note = (
            "Sobol' indices need the saltelli sampling (n (d + 2) members); "
            f"this study used {study.sampling}"
        )
    sens["sobol"] = sobol
    sens["sobol_note"] = note
    most: dict[str, str | None] = {}
    by = "sobol total order" if sobol is not None else "spearman |rho|"
    for name in outputs:
        score: list[float] = []
        if sobol is not None and sobol.get(name) is not None:
            score = [(-1.0 if v is None else v) for v in sobol[name]["total_order"]]
        else:
            score = [(-1.0 if r["rho"] is None else abs(r["rho"])) for r in spear[name]]
        j = int(np.argmax(score)) if score else 0
        most[name] = study.paths[j] if score and score[j] >= 0.0 else None
    sens["most_influential"] = most
    sens["most_influential_by"] = by

    bad = [m for m in ordered if m.failed in ("run_failed", "invalid_input")]
    lo, hi = prob["interval"]
    message = (
        f"{k_succ} of {n_est} members succeeded: P = {prob['estimate']:.4g} "
        f"({100 * study.confidence:g} % interval {lo:.4g} to {hi:.4g}, Clopper-Pearson)"
    )
    status = "succeeded"
    warnings = list(study.warnings)
    if bad:
        status = "failed"
        first = bad[0]
        message = (
            f"{len(bad)} of {study.members} members could not be judged (counted as failures); "
            f"member {first.index}: {first.failed}: {first.message}. " + message
        )
        warnings.append(message)
    units = {d.path: d.unit for d in study.dispersed}
    units.update(FIGURES[study.kind])
    return DispersionResult(
        status=status,
        message=message,
        kind=study.kind,
        study=study.as_dict(),
        members=ordered,
        probability=prob,
        failures=failures,
        statistics=statistics,
        statistics_success=statistics_success,
        sensitivity=sens,
        methods=_methods(study),
        units=units,
        warnings=warnings,
    )


def _methods(study: Study) -> dict[str, str]:
    independent = study.sampling == "mc"
    return {
        "sampling": {
            "mc": "plain Monte Carlo (numpy default_rng(seed).random)",
            "lhs": "Latin hypercube, scrambled (scipy.stats.qmc.LatinHypercube)",
            "sobol": "scrambled Sobol' points (scipy.stats.qmc.Sobol, random_base2)",
            "saltelli": "Saltelli design A, B, AB_i from scrambled Sobol' points in 2 d "
            "dimensions; probability, percentiles and correlations from A and B",
        }[study.sampling],
        "inverse_cdf": "scipy.stats ppf of each distribution (discrete: cumulative weights)",
        "interval": "clopper-pearson: exact binomial interval from scipy.stats.beta; "
        "wilson: Wilson score interval",
        "interval_assumes": (
            "independent members: exact for mc"
            if independent
            else "independent members, which this design's are not: for lhs the estimate's "
            "variance is at most N/(N-1) times that of mc, so the interval is close and "
            "usually conservative; for sobol and saltelli no such bound holds for a pass/fail "
            "output (use mc where the interval must be exact)"
        ),
        "percentiles": "numpy.percentile, linear interpolation (Hyndman-Fan type 7), over "
        "the members that have the figure; the others are counted as missing",
        "rank_correlation": "Spearman's rho (scipy.stats.spearmanr), two-sided p-value from "
        "the t distribution, over the members that have the figure",
        "sobol_indices": (
            "first order: Saltelli et al. 2010; total: Jansen 1999; intervals: percentile "
            f"bootstrap, {ST.BOOTSTRAP_RESAMPLES} resamples of the n base members"
            if study.sampling == "saltelli"
            else "not computed (needs sampling 'saltelli')"
        ),
    }
