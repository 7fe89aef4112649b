"""Dispersion studies: how likely a deployment is to succeed when its inputs are uncertain.

A study takes a *base request* (an analytical run, the body of
``POST /api/v1/analytical/simulate``, or an FE run, the ``params`` of an ``fe`` job), a list
of *dispersed inputs* (a field path of the base request with a distribution), a number of
*members*, a *seed* and a *sampling* method. Member ``k`` is the base request with the
``k``-th draw of the inputs; it is run and judged by *criteria* like the sizing search's.
The aggregate gives the success probability with a confidence interval, percentiles of the
summary figures and the sensitivity of each figure to each input (docs/dispersion.md).

Modules: :mod:`.fields` (dispersible fields, their limits, paths), :mod:`.distributions`,
:mod:`.sampling` (unit designs), :mod:`.criteria`, :mod:`.members` (runners and member
records), :mod:`.statistics`, :mod:`.study` (definition, fan-out helpers, aggregate,
one-process run), :mod:`.results`.
"""

from __future__ import annotations

from .criteria import CRITERIA, Criteria
from .distributions import Distribution
from .fields import FieldLimits
from .members import FIGURES, RUNNERS, Member, Outcome, run_analytical, run_fe
from .results import DispersionResult
from .study import (
    MAX_MEMBERS,
    Study,
    aggregate,
    evaluate_member,
    evaluate_members,
    run_study,
)

__all__ = [
    "CRITERIA",
    "FIGURES",
    "MAX_MEMBERS",
    "RUNNERS",
    "Criteria",
    "DispersionResult",
    "Distribution",
    "FieldLimits",
    "Member",
    "Outcome",
    "Study",
    "aggregate",
    "evaluate_member",
    "evaluate_members",
    "run_analytical",
    "run_fe",
    "run_study",
]
