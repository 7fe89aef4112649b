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


class Problems:
    """The errors of several independent checks, reported together (every bad field of a
    request in one answer, not the first alone).

    ``with problems.check(prefix): ...`` runs one check as :func:`reported` does but keeps
    its errors and goes on; :meth:`raise_any` raises them all at the end. A value assigned
    inside a failed check is not there afterwards: test :attr:`ok` (or the value) before a
    check that needs it.
    """

    def __init__(self) -> None:
        self.errors: list[dict] = []

    @contextmanager
    def check(self, prefix: Loc = (), rename: Mapping[str, Loc] | None = None) -> Iterator[None]:
        """One check whose :class:`RequestInvalid` (or core error, as :func:`reported`) is
        kept."""
        try:
            with reported(prefix, rename):
                yield
        except RequestInvalid as exc:
            self.errors.extend(exc.errors)

    def add(self, errors: list[dict]) -> None:
        """Errors found otherwise (the settings' limits)."""
        self.errors.extend(errors)

    @property
    def ok(self) -> bool:
        """No error so far."""
        return not self.errors

    def raise_any(self) -> None:
        """:class:`RequestInvalid` with every error kept, if any."""
        if self.errors:
            raise RequestInvalid(self.errors)
