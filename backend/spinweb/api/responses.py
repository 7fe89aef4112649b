"""The answer of a synchronous run: its result as JSON (orjson) or its table as CSV."""

from __future__ import annotations

from typing import Any

from fastapi import Response

from spinweb import service


def result_response(result: Any, fmt: str, csv_name: str) -> Response:
    """``result`` (a core result: ``to_data``, ``to_csv``) as JSON, or with ``fmt == "csv"``
    its CSV as an attachment named ``csv_name``."""
    if fmt == "csv":
        return Response(
            result.to_csv(),
            media_type="text/csv",
            headers={"Content-Disposition": f'attachment; filename="{csv_name}"'},
        )
    return Response(service.dumps(result.to_data()), media_type="application/json")
