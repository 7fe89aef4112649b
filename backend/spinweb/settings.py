"""Run-time settings from environment variables (prefix ``SPINWEB_``), docs/design.md §7.

=========================  ====================================================================
variable                   meaning (default)
=========================  ====================================================================
``SPINWEB_DATA_DIR``       folder for the database, the queue and results (``./data``)
``SPINWEB_DATABASE_URL``   job database (``sqlite:///<data_dir>/spinweb.db``)
``SPINWEB_QUEUE_URL``      job queue (``sqlite:///<data_dir>/queue.db``)
``SPINWEB_WORKERS``        local workers that ``spinweb serve`` starts (number of CPU cores)
``SPINWEB_API_KEY``        unset: the API is open; set: every ``/api/v1`` route but ``/health``
                           (every state-changing request and every read of jobs and results)
                           needs ``X-API-Key: <key>`` or ``Authorization: Bearer <key>``
``SPINWEB_CORS_ORIGINS``   origins allowed cross-origin (JSON list or comma-separated; unset:
                           none, no CORS headers at all)
``SPINWEB_MAX_BODY_BYTES`` largest request body (2097152); larger: 413, also when chunked
``SPINWEB_HOST``           address ``spinweb serve`` binds to (``127.0.0.1``)
``SPINWEB_PORT``           port of ``spinweb serve`` (``8000``)
``SPINWEB_MAX_SAMPLES``    most output samples of one simulation (100001, also the hard limit)
``SPINWEB_MAX_T_END``      longest simulated time [s] (1e6, also the hard limit)
``SPINWEB_MAX_STEPS``      most integrator steps of one analytical run (unset: the core's cap)
``SPINWEB_MAX_SIZING_CELLS`` most cells of a synchronous sizing request (256)
``SPINWEB_MAX_OPTIMIZE_VARIABLES`` most decision variables of a synchronous optimisation (40)
``SPINWEB_OPTIMIZE_TIME_LIMIT`` wall time [s] of a synchronous optimisation (120); then it
                           answers its best point so far (status limit_reached)
``SPINWEB_MAX_QUEUED_JOBS``  most jobs waiting in the queue (100); more are refused (422)
``SPINWEB_MAX_FE_NODE_STEPS`` largest FE job, nodes x time steps (1e12); larger: 422
``SPINWEB_JOB_TIME_LIMIT``   wall time [s] of one job attempt (28800); then it fails
``SPINWEB_JOB_MAX_ATTEMPTS`` attempts of a job whose worker was lost (3)
``SPINWEB_HEARTBEAT_INTERVAL`` seconds between a running job's heartbeats (2)
``SPINWEB_HEARTBEAT_TIMEOUT`` a running job silent this long [s] is retried or failed (60)
``SPINWEB_MAX_RESULT_BYTES`` largest stored job result (268435456); larger: the job fails
``SPINWEB_JOB_THREADS``      threads of a sizing or fe_ensemble job (cores / SPINWEB_WORKERS, >= 1)
``SPINWEB_QUEUE_POLL_INTERVAL`` longest wait [s] of an idle worker between queue polls (1)
``SPINWEB_MAX_DISPERSION_MEMBERS`` most members of a dispersion study (100000, the hard limit)
``SPINWEB_DISPERSION_CHUNK``  analytical members per queue task of a dispersion job (500)
``SPINWEB_FE_THREADS``       threads of one FE run when its request does not set ``threads`` (1)
=========================  ====================================================================

The limits can only be tightened: the request schemas enforce the hard limits
(:data:`spinweb.schemas.common.MAX_SAMPLES`, :data:`spinweb.schemas.common.MAX_T_END`) and the
endpoints and the CLI apply these settings on top.
"""

from __future__ import annotations

import json
import os
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from .core.dispersion.study import MAX_MEMBERS as MAX_DISPERSION_MEMBERS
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
    cors_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description=(
            "Origins allowed to call the API from a browser page elsewhere (CORS), as a JSON "
            "list or comma-separated; empty (the default): CORS stays closed, no CORS headers."
        ),
    )
    max_body_bytes: int = Field(
        2 * 1024 * 1024,
        ge=1024,
        description="Largest request body [bytes]; larger ones are refused with 413.",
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
    max_optimize_variables: int = Field(
        40,
        ge=1,
        description=(
            "Most decision variables (table knots, plus T or the peak power) of a synchronous "
            "POST /control/optimize [-]; larger problems run as jobs of kind 'optimize' "
            "(20 knots take about 1-2 s on 2 cores)."
        ),
    )
    optimize_time_limit: float = Field(
        120.0,
        gt=0,
        description=(
            "Wall time of a synchronous optimisation [s]; a longer one stops and answers its "
            "best point so far (status limit_reached, failure time_limit)."
        ),
    )
    max_steps: int | None = Field(
        None,
        ge=1,
        description=(
            "Most accepted integrator steps of one analytical run [-]; unset: the core's cap. "
            "A run that hits it stops early (status limit_reached, failure max_steps); the "
            "steps grow with omega t_end."
        ),
    )

    # job queue (spinweb.jobs, docs/deploy.md)
    max_queued_jobs: int = Field(
        100, ge=1, description="Most jobs waiting in the queue; more are refused with 429 [-]."
    )
    max_fe_node_steps: float = Field(
        1.0e12,
        gt=0,
        description=(
            "Largest FE job: nodes x time steps of spinweb.core.fe.estimate [-]; larger "
            "problems are refused with 422 and the estimate (the paper's case is 2.9e9)."
        ),
    )
    job_time_limit: float = Field(
        8 * 3600.0,
        gt=0,
        description="Wall time of one job attempt [s]; a job still running then fails.",
    )
    job_max_attempts: int = Field(
        3,
        ge=1,
        description=(
            "Attempts of a job whose worker stopped sending heartbeats (killed, lost) [-]; "
            "after the last one the job fails with the reason."
        ),
    )
    heartbeat_interval: float = Field(
        2.0, gt=0, description="Seconds between the heartbeats of a running job [s]."
    )
    heartbeat_timeout: float = Field(
        60.0,
        gt=0,
        description=(
            "A running job without a heartbeat for this long is retried or failed [s]; "
            "at least 3 heartbeat intervals."
        ),
    )
    max_result_bytes: int = Field(
        256 * 1024 * 1024,
        ge=1,
        description="Largest stored result (JSON + CSV) [bytes]; a larger one fails the job.",
    )
    job_threads: int | None = Field(
        None,
        ge=1,
        description="Threads of one sizing or fe_ensemble job [-]; unset: cores / SPINWEB_WORKERS, "
        "at least 1.",
    )
    max_dispersion_members: int = Field(
        MAX_DISPERSION_MEMBERS,
        ge=1,
        le=MAX_DISPERSION_MEMBERS,
        description="Most members of a dispersion study [-]; more are refused with 422.",
    )
    dispersion_chunk: int = Field(
        500,
        ge=1,
        le=MAX_DISPERSION_MEMBERS,
        description=(
            "Analytical members per queue task of a dispersion job [-] (about 1-2 s of work "
            "at 500); FE members run one per task."
        ),
    )
    fe_threads: int = Field(
        1,
        ge=1,
        le=256,
        description="Threads of one FE run's kernel when the request does not set `threads` "
        "[-]; 1: the serial kernel (the job workers run one job per core; docs/fe.md, "
        "'Threads').",
    )
    queue_poll_interval: float = Field(
        1.0,
        gt=0,
        le=60,
        description="Longest wait of an idle worker between polls of a SQLite queue [s].",
    )

    @field_validator("cors_origins", mode="before")
    @classmethod
    def _split_origins(cls, value: Any) -> Any:
        if isinstance(value, str):
            text = value.strip()
            if text.startswith("["):
                return json.loads(text)
            return [o.strip() for o in text.split(",") if o.strip()]
        return value

    @model_validator(mode="after")
    def _defaults_in_data_dir(self) -> Settings:
        if not self.database_url:
            self.database_url = f"sqlite:///{self.data_dir / 'spinweb.db'}"
        if not self.queue_url:
            self.queue_url = f"sqlite:///{self.data_dir / 'queue.db'}"
        if self.api_key is not None and not self.api_key.get_secret_value():
            self.api_key = None
        return self

    @model_validator(mode="after")
    def _heartbeat_fits_timeout(self) -> Settings:
        if self.heartbeat_timeout < 3 * self.heartbeat_interval:
            raise ValueError(
                "SPINWEB_HEARTBEAT_TIMEOUT must be at least 3 x SPINWEB_HEARTBEAT_INTERVAL "
                f"({self.heartbeat_timeout:g} s < 3 x {self.heartbeat_interval:g} s)"
            )
        return self


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process-wide settings, read once from the environment (``cache_clear()`` to reread)."""
    return Settings()
