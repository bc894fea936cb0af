# ShaftLab on PostgreSQL and Redis: api, worker, postgres, redis, each with a health check.
# Secrets come from the environment (or an .env file beside this one), never from this file:
#   POSTGRES_PASSWORD=...  SHAFTLAB_ADMIN_PASSWORD=...  docker compose up -d
# The API runs the migrations at start; the worker waits for it to be healthy.

x-shaftlab-env: &shaftlab-env
  DATABASE_URL: postgresql+psycopg://shaftlab:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}@postgres:5432/shaftlab
  BROKER_URL: redis://redis:6379/0
  COOKIE_SECURE: ${COOKIE_SECURE:-false}
  DATA_DIR: /data
  EMBEDDED_WORKER: "false"

services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: shaftlab
      POSTGRES_DB: shaftlab
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U shaftlab -d shaftlab"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  redis:
    image: redis:7
    command: ["redis-server", "--appendonly", "yes"]
    volumes:
      - redisdata:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  api:
    build: .
    image: shaftlab:latest
    command: ["shaftlab", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      <<: *shaftlab-env
      SHAFTLAB_ADMIN_PASSWORD: ${SHAFTLAB_ADMIN_PASSWORD:?set SHAFTLAB_ADMIN_PASSWORD}
      WEB_WORKERS: ${SHAFTLAB_WEB_WORKERS:-2}
    ports:
      - "127.0.0.1:${SHAFTLAB_PORT:-8000}:8000"
    volumes:
      - apidata:/data
    depends_on:
      postgres:
        condition: service_healthy
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/v1/health', timeout=3)"]
      interval: 10s
      timeout: 5s
      start_period: 20s
      retries: 10
    restart: unless-stopped

  worker:
    image: shaftlab:latest
    command: ["shaftlab", "worker", "--concurrency", "2", "--name", "worker@%h"]
    environment:
      <<: *shaftlab-env
    depends_on:
      api:
        condition: service_healthy
    healthcheck:
      test: ["CMD-SHELL", "celery -A worker.celery_app:celery_app inspect ping --timeout 5 -d worker@$$HOSTNAME"]
      interval: 30s
      timeout: 15s
      start_period: 30s
      retries: 5
    restart: unless-stopped

volumes:
  pgdata:
  redisdata:
  apidata:
