"""The JSON of every answer: orjson, numpy arrays written natively, NaN and infinities as
null (strict JSON), no walk over the numbers in Python."""

from __future__ import annotations

from typing import Any

import orjson

_OPTIONS = orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS


def _default(value: Any) -> Any:
    if hasattr(value, "tolist"):  # a numpy array orjson does not take (e.g. not contiguous)
        return value.tolist()
    raise TypeError(f"cannot encode {type(value).__name__} as JSON")


def dumps(data: Any, indent: bool = False) -> bytes:
    """``data`` as strict JSON (UTF-8 bytes); ``indent`` for people (two spaces)."""
    option = _OPTIONS | orjson.OPT_INDENT_2 if indent else _OPTIONS
    return orjson.dumps(data, default=_default, option=option)


def dumps_str(data: Any, indent: bool = False) -> str:
    """:func:`dumps` as text (the job store and the CLI write text)."""
    return dumps(data, indent).decode()
