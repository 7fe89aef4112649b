"""Exception handlers: bad input is 422 in FastAPI's shape, anything else a bare 500.

- ``RequestValidationError`` (schema, malformed JSON, NaN/Infinity literals): 422 with the
  errors normalised by :func:`spinweb.schemas.errors.normalize` (no echo of the input, which
  may be a non-finite number that JSON cannot carry).
- :class:`~spinweb.schemas.errors.RequestInvalid` (cross-field rules, limits) and a core
  ``InvalidInput`` that escaped a route: 422, ``loc`` under ``"body"``.
- any other exception: 500 ``{"detail": "internal server error"}``, logged, no traceback in
  the response.
"""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from spinweb.core.errors import InvalidInput
from spinweb.schemas.errors import RequestInvalid, from_invalid_input, normalize

log = logging.getLogger("spinweb.api")


def _unprocessable(errors: list[dict]) -> JSONResponse:
    return JSONResponse(status_code=422, content={"detail": errors})


async def _validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
    return _unprocessable(normalize(exc.errors()))


async def _request_invalid(request: Request, exc: RequestInvalid) -> JSONResponse:
    errors = [{**e, "loc": ["body", *e["loc"]]} for e in exc.errors]
    return _unprocessable(errors)


async def _invalid_input(request: Request, exc: InvalidInput) -> JSONResponse:
    return await _request_invalid(request, from_invalid_input(exc))


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unhandled error on %s %s", request.method, request.url.path)
    return JSONResponse(status_code=500, content={"detail": "internal server error"})


def install(app: FastAPI) -> None:
    """Register the handlers on ``app``."""
    app.add_exception_handler(RequestValidationError, _validation_error)  # type: ignore[arg-type]
    app.add_exception_handler(RequestInvalid, _request_invalid)  # type: ignore[arg-type]
    app.add_exception_handler(InvalidInput, _invalid_input)  # type: ignore[arg-type]
    app.add_exception_handler(Exception, _unexpected)
