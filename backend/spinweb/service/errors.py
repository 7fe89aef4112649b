"""The core's ``InvalidInput`` as a request error: the one place that maps a core field name
to the path of the field in the request body (docs/design.md, "Errors")."""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

from spinweb.core.errors import InvalidInput
from spinweb.schemas.errors import Loc, RequestInvalid, error

_INDEXED = re.compile(r"(\w+)\[(\d+)\]")


def field_loc(field: str) -> Loc:
    """A core field name as a path: ``cable.density`` -> ``("cable", "density")``,
    ``omega_max[2]`` -> ``("omega_max", 2)``."""
    out: list[str | int] = []
    for part in field.split("."):
        m = _INDEXED.fullmatch(part)
        if m:
            out += [m.group(1), int(m.group(2))]
        elif part:
            out.append(part)
    return tuple(out)


@contextmanager
def reported(prefix: Loc = (), rename: Mapping[str, Loc] | None = None) -> Iterator[None]:
    """Turn the core's ``InvalidInput`` and arithmetic overflow inside the block into
    :class:`RequestInvalid`.

    ``prefix`` is the path of the object the core checked (the core names fields relative
    to it); ``rename`` maps a field the core derived from others to the path of those
    (e.g. the flywheel's ``inertia_web`` comes from ``system``).
    """
    try:
        yield
    except InvalidInput as exc:
        field = str(exc.field)
        loc = (rename or {}).get(field)
        loc = (*prefix, *field_loc(field)) if loc is None else loc
        raise RequestInvalid([error(loc, str(exc.rule))]) from None
    except ArithmeticError as exc:  # OverflowError & co. from absurd but finite inputs
        raise RequestInvalid(
            [error(prefix, f"the numbers are out of range for the computation ({exc})")]
        ) from None


def under(prefix: Loc, exc: RequestInvalid) -> RequestInvalid:
    """``exc`` with every error's ``loc`` under ``prefix`` (a request inside a job body)."""
    return RequestInvalid([{**e, "loc": [*prefix, *e["loc"]]} for e in exc.errors])
