"""Use case: a dispersion study (job kind ``dispersion``, ``spinweb dispersion``;
docs/dispersion.md).

:func:`study` turns a validated request into the core's :class:`Study` with the settings'
limits (``SPINWEB_MAX_DISPERSION_MEMBERS``, ``SPINWEB_MAX_T_END``, ``SPINWEB_MAX_SAMPLES``;
the FE size limit counts every member). A study runs in one process (:func:`dispersion`, the
CLI) or fanned out over the job queue's workers: :func:`plan` splits it into chunks (an
analytical chunk of ``SPINWEB_DISPERSION_CHUNK`` members, one FE member per chunk),
:func:`run_chunk` runs one chunk anywhere and returns its member records, and
:func:`aggregate_members` makes the result from every record. All three give the same result:
the aggregate is a pure function of the study and its members.
"""

from __future__ import annotations

import json
import threading
from collections import OrderedDict
from collections.abc import Callable, Iterable
from typing import Any

from spinweb.core.dispersion import (
    DispersionResult,
    FieldLimits,
    Study,
    aggregate,
    evaluate_members,
    run_study,
)
from spinweb.schemas.dispersion import AnalyticalStudy, DispersionRequest, FEStudy
from spinweb.schemas.errors import RequestInvalid, error

from .analytical import limit_errors
from .errors import reported, under
from .fe import estimate_fe

MAX_MEMBERS_SETTING = "SPINWEB_MAX_DISPERSION_MEMBERS"
_CACHE_SIZE = 8
_cache: OrderedDict[str, Study] = OrderedDict()
_lock = threading.Lock()


def study(
    req: DispersionRequest,
    *,
    max_members: int | None = None,
    max_t_end: float | None = None,
    max_samples: int | None = None,
) -> Study:
    """The core's study of a validated request: the settings' limits (``max_members``:
    ``SPINWEB_MAX_DISPERSION_MEMBERS``, 422 at ``members`` naming it; ``max_t_end``,
    ``max_samples`` on the base and on a dispersed ``simulation.t_end``), then the core's
    rules, each error at its field (``dispersed.2.lower``, ``base.system.hub_radius``)."""
    if max_members is not None and req.members > max_members:
        raise RequestInvalid(
            [
                error(
                    ("members",),
                    f"Input should be less than or equal to {max_members} (the limit "
                    f"{MAX_MEMBERS_SETTING} = {max_members})",
                    "less_than_equal",
                    le=max_members,
                    limit=MAX_MEMBERS_SETTING,
                )
            ]
        )
    if isinstance(req, AnalyticalStudy):
        problems = limit_errors(req.base, max_samples, max_t_end)
        if problems:
            raise under(("base",), RequestInvalid(problems)) from None
    elif max_t_end is not None and req.base.simulation.t_end > max_t_end:
        raise RequestInvalid(
            [
                error(
                    ("base", "simulation", "t_end"),
                    f"Input should be less than or equal to {max_t_end:g}",
                    "less_than_equal",
                    le=max_t_end,
                )
            ]
        )
    limits = None
    if max_t_end is not None:
        limits = {"simulation.t_end": FieldLimits(0.0, False, float(max_t_end), True)}
    with reported():
        return Study.from_dict(req.model_dump(mode="json"), limits=limits)


def estimate(
    req: DispersionRequest,
    *,
    max_fe_node_steps: float | None = None,
    max_members: int | None = None,
    max_t_end: float | None = None,
    max_samples: int | None = None,
) -> dict[str, Any]:
    """The size of a study: ``model`` and ``members``; an FE study adds the FE estimate of
    all its members together (its base's run times ``members``), refused past
    ``SPINWEB_MAX_FE_NODE_STEPS``."""
    st = study(req, max_members=max_members, max_t_end=max_t_end, max_samples=max_samples)
    est: dict[str, Any] = {"model": st.model, "members": st.members}
    if isinstance(req, FEStudy):
        fe = estimate_fe(
            req.base,
            max_fe_node_steps,
            prefix=("base",),
            members=st.members,
            what=f"the FE dispersion study ({st.members} members)",
        )
        est.update({k: v for k, v in fe.items() if k != "members"})
    return est


def dispersion(
    req: DispersionRequest,
    *,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    max_members: int | None = None,
    max_t_end: float | None = None,
    max_samples: int | None = None,
) -> DispersionResult:
    """The whole study in this process (``workers`` threads), ``progress(done, total)``
    after each chunk, ``cancel()`` polled between members: a cancelled study is a result."""
    st = study(req, max_members=max_members, max_t_end=max_t_end, max_samples=max_samples)
    return run_study(st, workers=workers, progress=progress, cancel=cancel)


# ---- the fan-out ----------------------------------------------------------------------------


def cached_study(req: DispersionRequest) -> Study:
    """:func:`study` of a stored request, made once per process (a worker runs many chunks of
    one study: its validation and its design are made once)."""
    key = json.dumps(req.model_dump(mode="json"), sort_keys=True)
    with _lock:
        hit = _cache.get(key)
        if hit is not None:
            _cache.move_to_end(key)
            return hit
    st = study(req)
    with _lock:
        _cache[key] = st
        while len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)
    return st


def plan(req: DispersionRequest, chunk: int) -> list[tuple[int, int]]:
    """The chunks ``(start, stop)`` of a fan-out: ``chunk`` analytical members each (a few
    seconds of work for 500-1000), one FE member each."""
    st = cached_study(req)
    size = 1 if st.model == "fe" else max(1, int(chunk))
    return [(r.start, r.stop) for r in st.chunks(size)]


def run_chunk(
    req: DispersionRequest,
    start: int,
    stop: int,
    worker: str,
    cancel: Callable[[], bool] | None = None,
) -> list[dict[str, Any]]:
    """Members ``start .. stop - 1`` run and judged here, each recording ``worker``: their
    records (JSON-ready, exact through JSON); fewer when ``cancel()`` stopped the chunk (the
    members that ran to their end, in order)."""
    st = cached_study(req)
    members = evaluate_members(st, range(start, stop), cancel=cancel, worker=worker)
    return [m.to_dict() for m in members]


def aggregate_members(
    req: DispersionRequest, records: Iterable[Any], cancelled: bool = False
) -> DispersionResult:
    """The result from every member's record, each exactly once (any order); with
    ``cancelled``, of the members that ran before a cancel (status ``cancelled``)."""
    return aggregate(cached_study(req), list(records), cancelled=cancelled)
