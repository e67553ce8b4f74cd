# evojump on one Docker host: PostgreSQL, one API server, N workers.
#
#   export EVOJUMP_TOKEN="$(openssl rand -hex 32)" POSTGRES_PASSWORD="$(openssl rand -hex 16)"
#   docker compose -f deploy/compose.yaml up --build --scale worker=4
#
# Then http://localhost:8080 (dashboard) and, for writes,
#   curl -H "Authorization: Bearer $EVOJUMP_TOKEN" -H 'Content-Type: application/json' \
#        -d '{"preset": "profile1", "trials": 4}' localhost:8080/jobs
#
# Variables (from the shell or a deploy/.env file):
#   EVOJUMP_TOKEN      required: bearer token for POST requests, at least 16 bytes
#   POSTGRES_PASSWORD  required (no default: a committed password is a usable one); URL-safe
#                      characters only (it is put into a URL)
#   EVOJUMP_PORT       host port of the API (default 8080)
#   EVOJUMP_THREADS    simulation threads per worker container (default 2)
#   EVOJUMP_LEASE      lease length (default 30s): how long after a worker dies its trial
#                      is resumed by another worker
#
# `docker compose -f deploy/compose.yaml down` keeps the data; `down -v` deletes it.

name: evojump

x-evojump-image: &evojump-image
  image: evojump:local
  build:
    context: ..
    dockerfile: deploy/Dockerfile

x-evojump-database: &evojump-database
  EVOJUMP_DATABASE: postgres://evojump:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}@postgres:5432/evojump
  EVOJUMP_LEASE: ${EVOJUMP_LEASE:-30s}
  RUST_LOG: ${RUST_LOG:-info}

services:
  postgres:
    image: postgres:16
    restart: unless-stopped
    environment:
      POSTGRES_USER: evojump
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}
      POSTGRES_DB: evojump
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U evojump -d evojump"]
      interval: 5s
      timeout: 3s
      retries: 10
      start_period: 10s
    # No published port: only the evojump containers reach it, on the compose network.

  server:
    <<: *evojump-image
    command: ["serve", "--workers", "0"]
    restart: unless-stopped
    environment:
      <<: *evojump-database
      EVOJUMP_BIND: 0.0.0.0:8080
      EVOJUMP_TOKEN: ${EVOJUMP_TOKEN:?set EVOJUMP_TOKEN to the bearer token for writes}
    ports:
      - "${EVOJUMP_PORT:-8080}:8080"
    depends_on:
      postgres:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "curl", "-fsS", "-o", "/dev/null", "http://127.0.0.1:8080/healthz"]
      interval: 15s
      timeout: 3s
      retries: 3
      start_period: 10s
    stop_grace_period: 30s

  worker:
    <<: *evojump-image
    # One worker per container; scale with --scale worker=N. EVOJUMP_THREADS sets the
    # simulation threads of each (default 2 here, so 4 workers use 8 cores).
    command: ["worker", "--workers", "1"]
    restart: unless-stopped
    environment:
      <<: *evojump-database
      EVOJUMP_THREADS: ${EVOJUMP_THREADS:-2}
    depends_on:
      postgres:
        condition: service_healthy
      # The server runs the migrations at start; workers run them too (idempotent, and
      # PostgreSQL migrations take an advisory lock), so `started` is enough.
      server:
        condition: service_started
    # No HTTP port in a worker: the image's HEALTHCHECK does not apply.
    healthcheck:
      disable: true
    # SIGTERM: stop claiming, finish the generation in flight, release the lease, exit 0.
    stop_grace_period: 60s
    deploy:
      resources:
        limits:
          cpus: "2"
          memory: 1g

volumes:
  pgdata:
