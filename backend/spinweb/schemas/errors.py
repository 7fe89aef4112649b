"""One error format for bad input, shared by the REST API (422) and the CLI (exit code 2).

Every error is a dict in FastAPI's shape: ``{"loc": [...], "msg": "...", "type": "..."}``
(plus ``ctx`` when pydantic gives one). ``loc`` is the path of the field inside the request
body; the REST API puts ``"body"`` in front, as FastAPI does. The submitted value is not echoed
(it may be a non-finite number, which JSON cannot carry, or a large object).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any, TypeVar, overload

from pydantic import BaseModel, TypeAdapter, ValidationError

from .control import LAWS

M = TypeVar("M", bound=BaseModel)

# the tags of the discriminated unions, by the field that holds the union ("": the body)
_UNION_TAGS: dict[str, tuple[str, ...]] = {
    "control": LAWS,
    "release_control": LAWS,
}


def union_tags(parent: str, tags: tuple[str, ...]) -> None:
    """Declare the tags of a discriminated union held by the field ``parent`` ("": the body
    itself), so that :func:`normalize` takes them out of the error paths."""
    _UNION_TAGS[parent] = tags


Loc = tuple[str | int, ...]


class RequestInvalid(ValueError):
    """Bad input found after schema validation (cross-field rules, limits, core checks)."""

    def __init__(self, errors: Sequence[dict[str, Any]]) -> None:
        self.errors = [dict(e) for e in errors]
        super().__init__("; ".join(format_error(e) for e in self.errors))


def error(loc: Iterable[str | int], msg: str, type_: str = "value_error", **ctx: Any) -> dict:
    """One error dict."""
    out: dict[str, Any] = {"loc": list(loc), "msg": msg, "type": type_}
    if ctx:
        out["ctx"] = _json_safe(ctx)
    return out


def from_invalid_input(exc: Exception, prefix: Loc = ()) -> RequestInvalid:
    """A core ``InvalidInput(field, rule)`` as a :class:`RequestInvalid` under ``prefix``.

    A dotted ``field`` ("material.density") becomes a path.
    """
    field = str(getattr(exc, "field", "") or "")
    rule = str(getattr(exc, "rule", "") or exc)
    loc = (*prefix, *(p for p in field.split(".") if p))
    return RequestInvalid([error(loc, rule)])


@overload
def parse(model: type[M], data: Any) -> M: ...
@overload
def parse(model: TypeAdapter[Any], data: Any) -> Any: ...
def parse(model: Any, data: Any) -> Any:
    """Validate ``data`` (decoded JSON) against a model or a type adapter; errors as
    :class:`RequestInvalid` in the shared shape."""
    try:
        if isinstance(model, TypeAdapter):
            return model.validate_python(data)
        return model.model_validate(data)
    except ValidationError as exc:
        raise RequestInvalid(normalize(exc.errors(include_url=False))) from None


def _is_tag(loc: list[Any], i: int) -> bool:
    """``loc[i]`` is the tag pydantic puts in the path of a discriminated union."""
    if i == len(loc) - 1 or not isinstance(loc[i], str):
        return False
    parent = loc[i - 1] if i > 0 else ""
    if parent == "body" and i == 1:  # FastAPI's prefix: the body itself holds the union
        parent = ""
    return loc[i] in _UNION_TAGS.get(str(parent), ())


def normalize(errors: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Pydantic (or FastAPI) validation errors in the shared shape.

    - the tag that pydantic puts in the path of a discriminated union
      (``control.droop.torque_max``, ``fe.params.mesh_width`` in a job body) is removed:
      ``control.torque_max``, ``params.mesh_width``;
    - an unknown or missing tag is reported at the discriminator (``control.law``,
      ``kind``);
    - ``input`` and ``url`` are dropped, ``ctx`` is made JSON-safe.
    """
    out = []
    for e in errors:
        loc = list(e.get("loc", ()))
        typ = str(e.get("type", "value_error"))
        clean: list[str | int] = []
        for i, part in enumerate(loc):
            if not _is_tag(loc, i):
                clean.append(part)
        if typ in ("union_tag_invalid", "union_tag_not_found"):
            discriminator = (e.get("ctx") or {}).get("discriminator", "'law'")
            clean.append(str(discriminator).strip("'\""))
        item: dict[str, Any] = {"loc": clean, "msg": str(e.get("msg", "")), "type": typ}
        ctx = e.get("ctx")
        if ctx:
            item["ctx"] = _json_safe(ctx)
        out.append(item)
    return out


def format_error(e: dict[str, Any], skip_body: bool = True) -> str:
    """``"system.hub_radius: rule"`` for humans (the CLI)."""
    loc = list(e.get("loc", ()))
    if skip_body and loc[:1] == ["body"]:
        loc = loc[1:]
    path = ".".join(str(p) for p in loc) or "(request)"
    return f"{path}: {e.get('msg', '')}"


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, bool | int | str) or value is None:
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else str(value)
    return str(value)
