# spinweb image: the API + page (`spinweb serve`) or a job worker (`spinweb worker`).
# See docs/deploy.md. Build: docker build -t spinweb .   Run: docker compose up --scale worker=4

ARG PYTHON_VERSION=3.11
# both stages start from it: the official slim Python image, or any Debian bookworm image with
# python3 and its venv module (docs/deploy.md builds one without a registry)
ARG BASE_IMAGE=python:${PYTHON_VERSION}-slim-bookworm

# ---- build: a virtual environment with spinweb and its dependencies -------------------
FROM ${BASE_IMAGE} AS build
ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PYTHONDONTWRITEBYTECODE=1
# python3: the official image's /usr/local/bin/python3 and Debian's /usr/bin/python3 alike
RUN python3 -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH
WORKDIR /src
# the dependencies first, from pyproject.toml alone: this layer is reused until they change.
# Their test suites are not needed at run time (about 70 MB)
COPY pyproject.toml ./
RUN pip install --upgrade pip setuptools wheel \
 && python -c "import tomllib; print(*tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies'], sep='\n')" \
        > /tmp/requirements.txt \
 && pip install -r /tmp/requirements.txt \
 && site=$(python -c "import sysconfig; print(sysconfig.get_path('purelib'))") \
 && find "$site/numpy" "$site/scipy" "$site/numba" "$site/llvmlite" -depth -type d -name tests \
        -exec rm -rf {} +
# then spinweb itself (no test extras); pip, setuptools and wheel leave the environment
COPY README.md ./
COPY backend ./backend
RUN pip install --no-deps --no-build-isolation . \
 && pip uninstall --yes setuptools wheel pip

# ---- runtime: the venv, the page, a non-root user, a warm numba cache ----------------
FROM ${BASE_IMAGE} AS runtime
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
# the port is SPINWEB_PORT's, so `-e SPINWEB_PORT=9000` moves the server and its check alike
HEALTHCHECK --interval=15s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import os, sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:%s/api/v1/health' % os.environ.get('SPINWEB_PORT', '8000'), timeout=4).status != 200)"]
# binds SPINWEB_HOST:SPINWEB_PORT (0.0.0.0:8000)
CMD ["spinweb", "serve"]
