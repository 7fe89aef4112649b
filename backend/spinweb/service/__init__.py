"""The application's use cases: one function per use case, called alike by the REST API
(:mod:`spinweb.api`), the CLI (:mod:`spinweb.cli`) and the job worker (:mod:`spinweb.jobs`).

Each takes a validated request model (:mod:`spinweb.schemas`), builds the core's objects,
runs the core and returns the core's result (:mod:`spinweb.core.result`); a core
``InvalidInput`` becomes a :class:`~spinweb.schemas.errors.RequestInvalid` at the field's
path in the request (:mod:`.errors`, the one place that maps it). :mod:`.encode` writes the
JSON of every answer.

================  ==============================  =========================================
use case          function                        callers
================  ==============================  =========================================
analytical run    :func:`simulate`                POST /analytical/simulate, ``simulate``
budgets           :func:`budgets`                 POST /budgets, ``spinweb budgets``
flywheel          :func:`flywheel`                POST /flywheel, ``spinweb flywheel``
Fig. 14 search    :func:`sizing`                  POST /sizing/torque-power, ``sizing``, job
mission sizing    :func:`mission`                 POST /sizing/mission, ``spinweb mission``
FE run            :func:`fe`                      job ``fe``, ``spinweb fe``
FE ensemble       :func:`fe_ensemble`             job ``fe_ensemble``, ``fe --ensemble``
FE size           :func:`estimate_fe`             job submission, ``spinweb fe --estimate``
a job             :func:`check_job`, `run_job`    POST /jobs, the worker
================  ==============================  =========================================
"""

from .analytical import simulate
from .design import budgets, flywheel
from .encode import dumps, dumps_str
from .fe import estimate_fe, estimate_fe_ensemble, fe, fe_ensemble, fe_params
from .jobs import JobRun, check_job, run_job
from .sizing import mission, sizing

__all__ = [
    "JobRun",
    "budgets",
    "check_job",
    "dumps",
    "dumps_str",
    "estimate_fe",
    "estimate_fe_ensemble",
    "fe",
    "fe_ensemble",
    "fe_params",
    "flywheel",
    "mission",
    "run_job",
    "simulate",
    "sizing",
]
