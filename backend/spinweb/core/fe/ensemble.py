"""Ensembles of FE runs under a tiny perturbation: the spread of a chaotic deployment.

The web's state after a few hundred seconds can depend on its inputs beyond any physical
precision (docs/fe.md, "Sensitivity": changing ``omega_0`` in its ninth digit moves the
one-step case's taut fraction at 300 s from 0.96 to 0.66). One run then answers "does it
deploy?" by chance. :func:`run_ensemble` runs the request ``members`` times, member ``k`` with
the initial rate ``omega_0 (1 + k eps)`` (``k eps`` rad/s when ``omega_0`` is 0; member 0
is the request itself), in parallel threads (the kernels release the GIL), and returns
every member's summary, the spread of the summary numbers and the share of members that
deployed, reversed the hub, and so on.

The ensemble is the dispersion study's ``perturbation`` sampling of ``simulation.omega_0``
(docs/dispersion.md; the study's distribution takes its values from :func:`member_rates`) with
this module's member record, the full FE summary and series rather than a verdict. Its members
can run anywhere: :func:`run_members` runs any of them (a job queue's task runs one) and
returns their :func:`member_record` records, and :func:`ensemble_result` makes the result from
every record, whichever worker ran it; :func:`run_ensemble` is the same in one process.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Iterable, Mapping
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..limits import Limit
from ..result import Result, Status, records_csv
from ..timegrid import output_grid
from .params import FEParams
from .results import FEResult
from .solver import Cancel, Progress, run

DEFAULT_MEMBERS = 8
MAX_MEMBERS = 64
DEFAULT_PERTURBATION = 1e-9  # relative step of omega_0 between members
MAX_PERTURBATION = 1e-3  # larger is a parameter study, not a perturbation
# summary numbers whose spread is reported (min, median, max, mean over the members that ran)
STATISTICS = (
    "t_deployed",
    "omega_hub_min",
    "t_hub_reversal",
    "torque_peak",
    "power_hub_peak",
    "energy_hub",
    "corner_radius_final",
    "taut_fraction_final",
    "alpha_final",
    "nodes_wound_back",
    "energy_balance_max",
    "momentum_balance_max",
    "strain_max",
)
SUMMARY_UNITS = {
    "t_deployed": "s",
    "omega_hub_min": "rad/s",
    "t_hub_reversal": "s",
    "torque_peak": "N m",
    "power_hub_peak": "W",
    "energy_hub": "J",
    "corner_radius_final": "m",
    "taut_fraction_final": "1",
    "alpha_final": "rad",
    "nodes_wound_back": "1",
    "strain_max": "1",
}
FLAGS = ("deployed", "hub_reversed")  # share of members for which the summary flag is true
SERIES = ("taut_fraction", "corner_radius", "omega_hub", "arm_length", "attached_nodes")


LIMITS = {
    "members": Limit(ge=1, le=MAX_MEMBERS, integer=True),
    "perturbation": Limit(gt=0.0, le=MAX_PERTURBATION),
}
"""Ranges of the ensemble's own inputs (the request model reads them too)."""


def check_members(value: object) -> int:
    """``members`` validated: an integer in 1 .. ``MAX_MEMBERS``."""
    return LIMITS["members"].check_int("members", value)


def check_perturbation(value: object) -> float:
    """``perturbation`` validated: finite, in (0, ``MAX_PERTURBATION``]."""
    return LIMITS["perturbation"].check("perturbation", value)


def member_rates(omega_0: float, members: int, perturbation: float) -> list[float]:
    """Initial hub rates of the members [rad/s]: ``omega_0 (1 + k eps)``, or ``k eps``."""
    if omega_0 == 0.0:
        return [k * perturbation for k in range(members)]
    return [omega_0 * (1.0 + k * perturbation) for k in range(members)]


@dataclass
class EnsembleResult(Result):
    """Outcome of :func:`run_ensemble` (the result contract of :mod:`spinweb.core.result`).

    ``status`` is ``succeeded`` when every member reached ``t_end``, ``cancelled`` when
    the ensemble was stopped, else ``failed`` with ``failure = "member_failed"`` (the member's
    own ``status``, ``failure`` and message are in ``members``). ``members``
    holds each member's ``omega_0``, status, message and summary; ``statistics`` the min,
    median, max and mean of :data:`STATISTICS` over the members that succeeded (``None``
    entries, e.g. no reversal, left out, with their count in ``n``); ``fractions`` the share
    of succeeded members with each of :data:`FLAGS`; ``series`` the time grid ``t`` and, for
    each of :data:`SERIES`, one row per member.
    """

    status: Status
    message: str
    members: list[dict[str, Any]]
    statistics: dict[str, dict[str, float | int | None]]
    fractions: dict[str, float | None]
    series: dict[str, np.ndarray]
    inputs: dict[str, Any] = field(default_factory=dict)
    failure: str | None = None

    def payload(self) -> dict[str, Any]:
        """Members, statistics, fractions, the series (a row per member) and the inputs."""
        return {
            "members": self.members,
            "statistics": self.statistics,
            "fractions": self.fractions,
            "series": self.series,
            "inputs": self.inputs,
        }

    def to_csv(self) -> str:
        """One row per member: ``member, omega_0, status``, the :data:`STATISTICS` and
        :data:`FLAGS` of its summary, and the ``worker`` that ran it (empty in one process)."""
        rows = [
            {
                "member": m["member"],
                "omega_0": m["omega_0"],
                "status": m["status"],
                **{k: m["summary"].get(k) for k in (*STATISTICS, *FLAGS)},
                "worker": m.get("worker"),
            }
            for m in self.members
        ]
        return records_csv(rows, {"omega_0": "rad/s", **SUMMARY_UNITS})


def _spread(values: list[Any]) -> dict[str, float | int | None]:
    x = np.array([float(v) for v in values if v is not None], dtype=float)
    if x.size == 0:
        return {"n": 0, "min": None, "median": None, "max": None, "mean": None}
    return {
        "n": int(x.size),
        "min": float(x.min()),
        "median": float(np.median(x)),
        "max": float(x.max()),
        "mean": float(x.mean()),
    }


def member_request(p: FEParams, omega_0: float) -> FEParams:
    """Member with initial rate ``omega_0`` [rad/s] of the ensemble of ``p``: the request with
    that rate and no snapshots (an ensemble keeps summaries and series only)."""
    return replace(p, omega_0=float(omega_0), snapshots=0)


def member_record(k: int, omega_0: float, r: FEResult, worker: str | None = None) -> dict[str, Any]:
    """What the ensemble keeps of member ``k`` (initial rate ``omega_0`` [rad/s], run
    ``r``): its status, message, the :data:`STATISTICS` and :data:`FLAGS` of its summary,
    its warnings, the worker that ran it (``None`` in one process) and its :data:`SERIES`
    (``series``, one list per key). JSON-ready, exact through JSON."""
    summary = {key: r.summary.get(key) for key in (*STATISTICS, *FLAGS)}
    return {
        "member": int(k),
        "omega_0": float(omega_0),
        "status": r.status.value,
        "failure": r.failure,
        "message": r.message,
        "summary": summary,
        "warnings": list(r.warnings),
        "worker": worker,
        "series": {key: np.asarray(r.series[key], dtype=float).tolist() for key in SERIES},
    }


def run_members(
    params: FEParams | Mapping[str, Any],
    members: int,
    perturbation: float,
    indices: Iterable[int],
    worker: str | None = None,
    cancel: Cancel | None = None,
) -> list[dict[str, Any]]:
    """Members ``indices`` of the ensemble run here, one after the other: their
    :func:`member_record` records (each naming ``worker``). A member stopped by ``cancel()``
    and those after it are left out (the list is then shorter than ``indices``)."""
    p = FEParams.coerce(params)
    rates = member_rates(p.omega_0, check_members(members), check_perturbation(perturbation))
    out: list[dict[str, Any]] = []
    for k in indices:
        if cancel is not None and cancel():
            break
        r = run(member_request(p, rates[k]), cancel=cancel)
        if r.status == Status.CANCELLED:
            break
        out.append(member_record(k, rates[k], r, worker))
    return out


def _cancelled_record(k: int, omega_0: float) -> dict[str, Any]:
    return {
        "member": k,
        "omega_0": omega_0,
        "status": Status.CANCELLED.value,
        "failure": None,
        "message": "Cancelled before this member ran.",
        "summary": dict.fromkeys((*STATISTICS, *FLAGS)),
        "warnings": [],
        "worker": None,
        "series": {},
    }


def ensemble_result(
    params: FEParams | Mapping[str, Any],
    members: int,
    perturbation: float,
    records: Iterable[Mapping[str, Any]],
    cancelled: bool = False,
) -> EnsembleResult:
    """The ensemble's result from its members' :func:`member_record` records, each exactly once
    (any order): a pure function of the request and the records, whichever process or worker
    ran each member. With ``cancelled``, members without a record count as cancelled (else a
    missing or repeated member is a ``ValueError``)."""
    p = FEParams.coerce(params)
    n = check_members(members)
    eps = check_perturbation(perturbation)
    rates = member_rates(p.omega_0, n, eps)
    by_index: dict[int, Mapping[str, Any]] = {}
    for rec in records:
        k = int(rec["member"])
        if not 0 <= k < n or k in by_index:
            raise ValueError(f"member {k} is out of range or recorded twice")
        by_index[k] = rec
    missing = [k for k in range(n) if k not in by_index]
    if missing and not cancelled:
        raise ValueError(f"members without a record: {missing[:5]}")
    recs = [by_index.get(k) or _cancelled_record(k, rates[k]) for k in range(n)]
    out_members = [{k: v for k, v in rec.items() if k != "series"} for rec in recs]
    ok = [m for m in out_members if m["status"] == "succeeded"]
    statistics = {k: _spread([m["summary"][k] for m in ok]) for k in STATISTICS}
    fractions: dict[str, float | None] = {
        k: (sum(1 for m in ok if m["summary"][k]) / len(ok)) if ok else None for k in FLAGS
    }
    t = output_grid(p.t_end, p.samples)
    series: dict[str, np.ndarray] = {"t": t}
    for key in SERIES:
        rows = np.full((n, p.samples), np.nan)
        for k, rec in enumerate(recs):
            s = rec["series"].get(key)
            if s is not None:  # JSON writes NaN as null
                v = np.array([np.nan if x is None else x for x in s], dtype=float)
                rows[k, : v.shape[0]] = v
        series[key] = rows
    statuses = {m["status"] for m in out_members}
    failure = None
    if statuses == {"succeeded"}:
        status, message = Status.SUCCEEDED, f"All {n} members reached t_end."
    elif "cancelled" in statuses:
        status = Status.CANCELLED
        message = f"Cancelled; {len(ok)} of {n} members had reached t_end."
    else:
        bad = next(m for m in out_members if m["status"] != "succeeded")
        status, failure = Status.FAILED, "member_failed"
        message = f"{n - len(ok)} of {n} members failed; member {bad['member']}: {bad['message']}"
    inputs = {**p.as_dict(), "members": n, "perturbation": eps}
    return EnsembleResult(
        status, message, out_members, statistics, fractions, series, inputs, failure
    )


def run_ensemble(
    params: FEParams | Mapping[str, Any],
    members: int = DEFAULT_MEMBERS,
    perturbation: float = DEFAULT_PERTURBATION,
    workers: int | None = None,
    progress: Progress | None = None,
    cancel: Cancel | None = None,
) -> EnsembleResult:
    """Run ``members`` copies of an FE request with perturbed initial rates (module doc), in
    this process.

    ``workers`` threads run members at once (default: the machine's cores, at most
    ``members``); ``progress(fraction, message)`` reports the members' mean progress,
    ``cancel()`` stops every member at its next check. The members are those of the job
    queue's fan-out (:func:`run_members`, :func:`ensemble_result`), bit for bit.
    """
    p = FEParams.coerce(params)
    n = check_members(members)
    eps = check_perturbation(perturbation)
    rates = member_rates(p.omega_0, n, eps)
    threads = max(1, min(n, workers if workers is not None else (os.cpu_count() or 1)))
    done = [0.0] * n
    lock = threading.Lock()
    stopped = threading.Event()

    def is_cancelled() -> bool:
        if cancel is not None and cancel():
            stopped.set()
        return stopped.is_set()

    def one(k: int) -> FEResult:
        def report(fraction: float, message: str) -> None:
            if progress is None:
                return
            with lock:  # reported under the lock, so the total never steps back
                done[k] = fraction
                total = sum(done) / n
                finished = sum(1 for f in done if f >= 1.0)
                progress(total, f"{finished} of {n} members done; member {k}: {message}")

        return run(member_request(p, rates[k]), progress=report, cancel=is_cancelled)

    with ThreadPoolExecutor(max_workers=threads) as pool:
        futures = [pool.submit(one, k) for k in range(n)]
        try:
            finished_first, _ = wait(futures, return_when=FIRST_EXCEPTION)
            for f in finished_first:
                exc = f.exception()
                if exc is not None:
                    raise exc
            results = [f.result() for f in futures]
        except BaseException:
            # Ctrl-C or a member's exception: stop the running members (and those not yet
            # started) before the pool's exit waits for them
            stopped.set()
            raise

    records = [member_record(k, rates[k], r) for k, r in enumerate(results)]
    return ensemble_result(p, n, eps, records)
