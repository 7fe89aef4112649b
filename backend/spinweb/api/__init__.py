"""REST API (docs/design.md §5): ``spinweb.api:app``, or :func:`create_app` for custom settings."""

from .main import API_PREFIX, create_app

app = create_app()

__all__ = ["API_PREFIX", "app", "create_app"]
