"""Dependencies of the routes, as ``Annotated`` aliases."""

from __future__ import annotations

import secrets
from typing import Annotated

from fastapi import Depends, HTTPException, Request, Security, status
from fastapi.security import APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer

from spinweb.settings import Settings, get_settings


async def app_settings(request: Request) -> Settings:
    """The settings the app was created with (``create_app(settings)``).

    The dependencies here are ``async``: FastAPI runs a plain ``def`` dependency in its thread
    pool, a thread hop per dependency and request for work of a few attribute reads
    (docs/benchmarks.md, "HTTP path")."""
    settings = getattr(request.app.state, "settings", None)
    return settings if settings is not None else get_settings()


SettingsDep = Annotated[Settings, Depends(app_settings)]

_api_key_header = APIKeyHeader(name="X-API-Key", auto_error=False)
_bearer = HTTPBearer(auto_error=False)


async def require_api_key(
    settings: SettingsDep,
    api_key: Annotated[str | None, Security(_api_key_header)] = None,
    bearer: Annotated[HTTPAuthorizationCredentials | None, Security(_bearer)] = None,
) -> None:
    """With ``SPINWEB_API_KEY`` set, the request must carry it (X-API-Key or Bearer)."""
    if settings.api_key is None:
        return
    expected = settings.api_key.get_secret_value().encode()
    given = api_key if api_key is not None else (bearer.credentials if bearer else None)
    if given is None or not secrets.compare_digest(given.encode(), expected):
        raise HTTPException(
            status_code=status.HTTP_401_UNAUTHORIZED,
            detail="missing or wrong API key (X-API-Key header or Authorization: Bearer)",
            headers={"WWW-Authenticate": "Bearer"},
        )


ApiKeyDep = Depends(require_api_key)
