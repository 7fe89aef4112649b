# spinweb scale-out: the API, Redis (queue), PostgreSQL (job records) and N workers with the
# same task code.   docker compose up --build --scale worker=4      (docs/deploy.md)
name: spinweb

x-spinweb-env: &spinweb-env
  SPINWEB_DATABASE_URL: postgresql://spinweb:${POSTGRES_PASSWORD:-spinweb}@postgres:5432/spinweb
  SPINWEB_QUEUE_URL: redis://redis:6379/0
  SPINWEB_DATA_DIR: /data
  SPINWEB_API_KEY: ${SPINWEB_API_KEY:-}
  SPINWEB_MAX_QUEUED_JOBS: ${SPINWEB_MAX_QUEUED_JOBS:-100}
  SPINWEB_MAX_FE_NODE_STEPS: ${SPINWEB_MAX_FE_NODE_STEPS:-1e12}
  SPINWEB_JOB_TIME_LIMIT: ${SPINWEB_JOB_TIME_LIMIT:-28800}
  SPINWEB_JOB_MAX_ATTEMPTS: ${SPINWEB_JOB_MAX_ATTEMPTS:-3}
  SPINWEB_HEARTBEAT_TIMEOUT: ${SPINWEB_HEARTBEAT_TIMEOUT:-60}

services:
  api:
    build: .
    image: spinweb:latest
    # binds the image's SPINWEB_HOST:SPINWEB_PORT, 0.0.0.0:8000
    command: ["spinweb", "serve", "--workers", "0"]
    environment:
      <<: *spinweb-env
    ports:
      - "${SPINWEB_PORT:-8000}:8000"
    volumes:
      - api-data:/data
      - numba-cache:/var/cache/spinweb/numba
    depends_on:
      postgres:
        condition: service_healthy
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import os, sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:%s/api/v1/health' % os.environ.get('SPINWEB_PORT', '8000'), timeout=4).status != 200)"]
      interval: 15s
      timeout: 5s
      retries: 3
      start_period: 30s
    stop_signal: SIGINT
    restart: unless-stopped

  worker:
    build: .
    image: spinweb:latest
    command: ["spinweb", "worker"]
    environment:
      <<: *spinweb-env
      SPINWEB_JOB_THREADS: ${SPINWEB_JOB_THREADS:-1}
    volumes:
      - numba-cache:/var/cache/spinweb/numba
    depends_on:
      postgres:
        condition: service_healthy
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "spinweb", "worker", "--check"]
      interval: 30s
      timeout: 10s
      retries: 3
      start_period: 20s
    # SIGINT: Huey's graceful stop; running jobs go back to the queue within seconds
    stop_signal: SIGINT
    stop_grace_period: 30s
    restart: unless-stopped

  redis:
    image: redis:7-bookworm
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  postgres:
    image: postgres:16-bookworm
    environment:
      POSTGRES_USER: spinweb
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-spinweb}
      POSTGRES_DB: spinweb
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U spinweb -d spinweb"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

volumes:
  api-data:
  numba-cache:
  redis-data:
  postgres-data:
