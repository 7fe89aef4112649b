# spinweb image: the API + page (`spinweb serve`) or a job worker (`spinweb worker`).
# See docs/deploy.md. Build: docker build -t spinweb .   Run: docker compose up --scale worker=4

ARG PYTHON_VERSION=3.11

# ---- build: a virtual environment with spinweb and its dependencies -------------------
FROM python:${PYTHON_VERSION}-slim-bookworm AS build
ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PYTHONDONTWRITEBYTECODE=1
RUN python -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH
WORKDIR /src
COPY pyproject.toml README.md ./
COPY backend ./backend
RUN pip install --upgrade pip setuptools wheel \
 && pip install .

# ---- runtime: the venv, the page, a non-root user, a warm numba cache ----------------
FROM python:${PYTHON_VERSION}-slim-bookworm AS runtime
ARG UID=10001
RUN groupadd --system --gid ${UID} spinweb \
 && useradd --system --uid ${UID} --gid spinweb --home-dir /app --no-create-home \
        --shell /usr/sbin/nologin spinweb \
 && mkdir -p /app /data /var/cache/spinweb/numba \
 && chown -R spinweb:spinweb /app /data /var/cache/spinweb
ENV PATH=/opt/venv/bin:$PATH \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    NUMBA_CACHE_DIR=/var/cache/spinweb/numba \
    SPINWEB_DATA_DIR=/data \
    SPINWEB_FRONTEND_DIR=/app/frontend \
    SPINWEB_HOST=0.0.0.0 \
    SPINWEB_PORT=8000
COPY --from=build /opt/venv /opt/venv
COPY --chown=spinweb:spinweb frontend /app/frontend
USER spinweb
WORKDIR /app
# compile every numba kernel now (tiny simulate, FE run and sizing) into NUMBA_CACHE_DIR,
# which stays writable: a host with another CPU recompiles there once
RUN python -m spinweb.jobs.warm
VOLUME ["/data"]
EXPOSE 8000
# Huey's consumer stops gracefully on SIGINT (SIGTERM is its immediate stop); the API and
# the workers hand running jobs back to the queue on either
STOPSIGNAL SIGINT
HEALTHCHECK --interval=15s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/api/v1/health', timeout=4).status != 200)"]
CMD ["spinweb", "serve", "--host", "0.0.0.0", "--port", "8000"]
