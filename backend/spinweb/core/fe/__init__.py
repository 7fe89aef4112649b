"""3D explicit finite-element model of the spin deployment of the web (docs/design.md §4).

Public API
----------
:class:`FEParams`
    Validated inputs (``FEParams.from_dict(params)``, the ``params`` of an ``fe`` job).
:func:`estimate`
    Nodes, elements, time step, steps and cost of a run, without running it.
:func:`run`
    The run itself, with ``progress(fraction, message)`` and cooperative ``cancel()``;
    returns an :class:`FEResult`.
:func:`run_from_file`
    :func:`run` on a JSON request file.
:func:`run_ensemble`
    The same request run several times with the initial rate perturbed in its ninth digit,
    in parallel threads: the spread of a chaotic deployment (:class:`EnsembleResult`).

Modules: :mod:`.params` (inputs), :mod:`.mesh` (net and model), :mod:`.fold` (folded and
deployed geometries), :mod:`.kernels` (compiled step), :mod:`.reference` (the same step in
plain numpy), :mod:`.solver` (time loop), :mod:`.results` (result object), :mod:`.ensemble`
(perturbed ensembles).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .ensemble import EnsembleResult, ensemble_result, run_ensemble, run_members
from .fold import build_model, tie_ring_index
from .mesh import CONTACT, FREE, TIED, Model
from .params import FEParams
from .results import SERIES_UNITS, FEResult, Snapshots
from .solver import Cancel, Progress, estimate, plan, run


def run_from_file(
    path: str | Path, progress: Progress | None = None, cancel: Cancel | None = None
) -> FEResult:
    """Run the FE request in the JSON file ``path`` (an fe job's ``params``, or a job body
    ``{"kind": "fe", "params": {...}}``)."""
    data: Any = json.loads(Path(path).read_text())
    if isinstance(data, Mapping) and "params" in data and data.get("kind", "fe") == "fe":
        data = data["params"]
    return run(data, progress=progress, cancel=cancel)


__all__ = [
    "CONTACT",
    "FREE",
    "SERIES_UNITS",
    "TIED",
    "Cancel",
    "EnsembleResult",
    "FEParams",
    "FEResult",
    "Model",
    "Progress",
    "Snapshots",
    "build_model",
    "ensemble_result",
    "estimate",
    "plan",
    "run",
    "run_ensemble",
    "run_from_file",
    "run_members",
    "tie_ring_index",
]
