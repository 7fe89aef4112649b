"""Run-time settings from environment variables (prefix ``SPINWEB_``), design.md §7.

=========================  ====================================================================
variable                   meaning (default)
=========================  ====================================================================
``SPINWEB_DATA_DIR``       folder for the database, the queue and results (``./data``)
``SPINWEB_DATABASE_URL``   job database (``sqlite:///<data_dir>/spinweb.db``)
``SPINWEB_QUEUE_URL``      job queue (``sqlite:///<data_dir>/queue.db``)
``SPINWEB_WORKERS``        local workers that ``spinweb serve`` starts (number of CPU cores)
``SPINWEB_API_KEY``        unset: the API is open; set: every ``/api/v1`` route but ``/health``
                           needs ``X-API-Key: <key>`` or ``Authorization: Bearer <key>``
``SPINWEB_HOST``           address ``spinweb serve`` binds to (``127.0.0.1``)
``SPINWEB_PORT``           port of ``spinweb serve`` (``8000``)
``SPINWEB_MAX_SAMPLES``    most output samples of one simulation (100001, also the hard limit)
``SPINWEB_MAX_T_END``      longest simulated time [s] (1e6, also the hard limit)
``SPINWEB_MAX_STEPS``      most integrator steps of one analytical run (unset: the core's cap)
``SPINWEB_MAX_SIZING_CELLS`` most cells of a synchronous sizing request (256)
=========================  ====================================================================

The limits can only be tightened: the request schemas enforce the hard limits
(:data:`spinweb.schemas.common.MAX_SAMPLES`, :data:`spinweb.schemas.common.MAX_T_END`) and the
endpoints and the CLI apply these settings on top.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from pydantic import Field, SecretStr, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from .schemas.common import MAX_SAMPLES, MAX_T_END


class Settings(BaseSettings):
    """spinweb settings; every field can be set as ``SPINWEB_<FIELD>`` in the environment."""

    model_config = SettingsConfigDict(env_prefix="SPINWEB_", extra="ignore")

    data_dir: Path = Field(Path("data"), description="Data folder (database, queue, results).")
    database_url: str | None = Field(
        None, description="Job database URL; default a SQLite file in the data folder."
    )
    queue_url: str | None = Field(
        None, description="Job queue URL; default a SQLite queue file in the data folder."
    )
    workers: int = Field(
        default_factory=lambda: os.cpu_count() or 1,
        ge=0,
        description="Local workers started by `spinweb serve` (default: number of CPU cores).",
    )
    api_key: SecretStr | None = Field(
        None, description="API key; unset (or empty) leaves the API open."
    )
    host: str = Field("127.0.0.1", description="Bind address of `spinweb serve`.")
    port: int = Field(8000, ge=1, le=65535, description="Port of `spinweb serve`.")
    max_samples: int = Field(
        MAX_SAMPLES, ge=2, le=MAX_SAMPLES, description="Most samples of one simulation [-]."
    )
    max_t_end: float = Field(
        MAX_T_END, gt=0, le=MAX_T_END, description="Longest simulated time t_end [s]."
    )

    max_sizing_cells: int = Field(
        256,
        ge=1,
        description=(
            "Most cells (omega_max x hub_radius) of a synchronous sizing request [-]; larger "
            "grids run as jobs of kind 'sizing' (about 1 s per 64 cells on 2 cores)."
        ),
    )
    max_steps: int | None = Field(
        None,
        ge=1,
        description=(
            "Most accepted integrator steps of one analytical run [-]; unset: the core's cap. "
            "A run that hits it stops early (status < 0); the steps grow with omega t_end."
        ),
    )

    @model_validator(mode="after")
    def _defaults_in_data_dir(self) -> Settings:
        if not self.database_url:
            self.database_url = f"sqlite:///{self.data_dir / 'spinweb.db'}"
        if not self.queue_url:
            self.queue_url = f"sqlite:///{self.data_dir / 'queue.db'}"
        if self.api_key is not None and not self.api_key.get_secret_value():
            self.api_key = None
        return self


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process-wide settings, read once from the environment (``cache_clear()`` to reread)."""
    return Settings()
