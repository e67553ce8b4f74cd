-- evojump schema, PostgreSQL. Times are Unix milliseconds; genomes are JSON arrays of f64.

CREATE TABLE jobs (
    id            BIGSERIAL PRIMARY KEY,
    name          TEXT    NOT NULL,
    summary       TEXT    NOT NULL,
    -- The fully explicit job request: re-validating it gives the same job.
    spec          TEXT    NOT NULL,
    seed          BIGINT  NOT NULL,
    trials        BIGINT  NOT NULL CHECK (trials > 0),
    generations   BIGINT  NOT NULL CHECK (generations > 0),
    population    BIGINT  NOT NULL CHECK (population > 1),
    status        TEXT    NOT NULL DEFAULT 'queued'
                  CHECK (status IN ('queued', 'running', 'done', 'cancelled', 'failed')),
    error         TEXT,
    created_at    BIGINT  NOT NULL,
    started_at    BIGINT,
    finished_at   BIGINT
);
CREATE INDEX jobs_by_status ON jobs (status, id);

CREATE TABLE trials (
    job_id            BIGINT  NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    trial             BIGINT  NOT NULL,
    status            TEXT    NOT NULL DEFAULT 'pending'
                      CHECK (status IN ('pending', 'running', 'done', 'cancelled')),
    lease_owner       TEXT,
    lease_expires_at  BIGINT,
    -- Incremented by every claim: the fence that refuses a stale worker's writes.
    attempt           BIGINT  NOT NULL DEFAULT 0,
    generations_done  BIGINT  NOT NULL DEFAULT 0,
    evaluations       BIGINT  NOT NULL DEFAULT 0,
    best_fitness      DOUBLE PRECISION,
    best_genome       TEXT,
    best_generation   BIGINT ,
    started_at        BIGINT,
    finished_at       BIGINT,
    PRIMARY KEY (job_id, trial)
);
CREATE INDEX trials_claimable ON trials (status, lease_expires_at);

CREATE TABLE generations (
    job_id         BIGINT           NOT NULL,
    trial          BIGINT           NOT NULL,
    generation     BIGINT           NOT NULL,
    best_fitness   DOUBLE PRECISION NOT NULL,
    mean_fitness   DOUBLE PRECISION NOT NULL,
    worst_fitness  DOUBLE PRECISION NOT NULL,
    diversity      DOUBLE PRECISION NOT NULL,
    mode           TEXT             NOT NULL CHECK (mode IN ('explore', 'exploit')),
    p_c            DOUBLE PRECISION NOT NULL,
    p_m            DOUBLE PRECISION NOT NULL,
    sigma          DOUBLE PRECISION NOT NULL,
    best_genome    TEXT             NOT NULL,
    evaluations    BIGINT           NOT NULL,
    created_at     BIGINT           NOT NULL,
    PRIMARY KEY (job_id, trial, generation),
    FOREIGN KEY (job_id, trial) REFERENCES trials (job_id, trial) ON DELETE CASCADE
);

-- The latest GA state of each trial: enough to resume bit-identically.
CREATE TABLE checkpoints (
    job_id      BIGINT  NOT NULL,
    trial       BIGINT  NOT NULL,
    generation  BIGINT  NOT NULL,
    state       TEXT    NOT NULL,
    PRIMARY KEY (job_id, trial),
    FOREIGN KEY (job_id, trial) REFERENCES trials (job_id, trial) ON DELETE CASCADE
);

-- Every evaluated individual, for jobs with record_evaluations.
CREATE TABLE evaluations (
    job_id      BIGINT           NOT NULL,
    trial       BIGINT           NOT NULL,
    generation  BIGINT           NOT NULL,
    individual  BIGINT           NOT NULL,
    genome      TEXT             NOT NULL,
    fitness     DOUBLE PRECISION NOT NULL,
    PRIMARY KEY (job_id, trial, generation, individual),
    FOREIGN KEY (job_id, trial) REFERENCES trials (job_id, trial) ON DELETE CASCADE
);
