# syntax=docker/dockerfile:1
#
# evojump container image. The build context is the repository root:
#
#   docker build -f deploy/Dockerfile -t evojump .
#
# The same image runs every role: `serve` (the default CMD: API + dashboard + in-process
# workers), `serve --workers 0` (API only) and `worker` (workers only).
# deploy/Dockerfile.dockerignore keeps target/, databases and .git out of the context.

############################ builder ############################
FROM rust:1-bookworm AS builder
WORKDIR /src

# 1. Dependencies only, cached until Cargo.toml or Cargo.lock change: build the manifest
#    against dummy targets. The manifest declares a lib, a bin and a [[bench]] (benches/
#    model.rs), and cargo refuses a manifest whose declared target file is missing.
COPY Cargo.toml Cargo.lock ./
RUN mkdir -p src benches \
    && echo 'fn main() {}' > src/main.rs \
    && touch src/lib.rs \
    && echo 'fn main() {}' > benches/model.rs \
    && cargo build --release --locked \
    && rm -rf src benches

# 2. The real build. Compile-time inputs besides src/: `sqlx::migrate!` embeds migrations/
#    (sqlite/, and postgres/ once that backend lands) and the dashboard is embedded with
#    include_bytes!, so both are copied before building.
COPY migrations ./migrations
COPY dashboard ./dashboard
COPY benches ./benches
COPY src ./src
# COPY keeps the files' mtimes, which can be older than the dummy build: drop the dummy
# crate's artefacts so cargo rebuilds evojump itself (the dependencies stay cached).
RUN rm -rf target/release/.fingerprint/evojump-* \
           target/release/deps/evojump-* target/release/deps/libevojump-* \
           target/release/evojump target/release/libevojump.* \
    && cargo build --release --locked --bin evojump \
    && cp target/release/evojump /usr/local/bin/evojump \
    && /usr/local/bin/evojump --version

############################ runtime ############################
FROM debian:bookworm-slim AS runtime

# ca-certificates: TLS to a managed database; curl: the HEALTHCHECK below. Nothing else.
# Unpinned on purpose: bookworm's point releases only bring security fixes.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends ca-certificates curl \
    && rm -rf /var/lib/apt/lists/*

RUN groupadd --system --gid 10001 evojump \
    && useradd --system --uid 10001 --gid 10001 --home-dir /data --no-create-home \
       --shell /usr/sbin/nologin evojump \
    && mkdir -p /data \
    && chown 10001:10001 /data

COPY --from=builder /usr/local/bin/evojump /usr/local/bin/evojump

# Without a database URL the image keeps its data in SQLite on the /data volume; pass
# EVOJUMP_DATABASE=postgres://... to share one database between many containers.
ENV EVOJUMP_BIND=0.0.0.0:8080 \
    EVOJUMP_DATABASE=sqlite:///data/evojump.db
VOLUME ["/data"]
WORKDIR /data
# Numeric, so that Kubernetes' runAsNonRoot can check it.
USER 10001:10001
EXPOSE 8080

# For `serve` containers. A `worker` container has no HTTP port: disable the check there
# (compose: `healthcheck: {disable: true}`; Kubernetes ignores HEALTHCHECK).
HEALTHCHECK --interval=15s --timeout=3s --start-period=10s --retries=3 \
    CMD ["curl", "-fsS", "-o", "/dev/null", "http://127.0.0.1:8080/healthz"]

# The binary handles SIGTERM itself (stop claiming, finish the generation in flight, release
# the lease, exit 0), so it can run as PID 1 without an init.
STOPSIGNAL SIGTERM
ENTRYPOINT ["evojump"]
CMD ["serve"]
