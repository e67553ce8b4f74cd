-- evojump schema, SQLite. Times are Unix milliseconds; genomes are JSON arrays of f64.

CREATE TABLE jobs (
    id            INTEGER PRIMARY KEY AUTOINCREMENT,
    name          TEXT    NOT NULL,
    summary       TEXT    NOT NULL,
    -- The fully explicit job request: re-validating it gives the same job.
    spec          TEXT    NOT NULL,
    seed          INTEGER NOT NULL,
    trials        INTEGER NOT NULL CHECK (trials > 0),
    generations   INTEGER NOT NULL CHECK (generations > 0),
    population    INTEGER NOT NULL CHECK (population > 1),
    status        TEXT    NOT NULL DEFAULT 'queued'
                  CHECK (status IN ('queued', 'running', 'done', 'cancelled', 'failed')),
    error         TEXT,
    created_at    INTEGER NOT NULL,
    started_at    INTEGER,
    finished_at   INTEGER
);
CREATE INDEX jobs_by_status ON jobs (status, id);

CREATE TABLE trials (
    job_id            INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    trial             INTEGER NOT NULL,
    status            TEXT    NOT NULL DEFAULT 'pending'
                      CHECK (status IN ('pending', 'running', 'done', 'cancelled')),
    lease_owner       TEXT,
    lease_expires_at  INTEGER,
    -- Incremented by every claim: the fence that refuses a stale worker's writes.
    attempt           INTEGER NOT NULL DEFAULT 0,
    generations_done  INTEGER NOT NULL DEFAULT 0,
    evaluations       INTEGER NOT NULL DEFAULT 0,
    best_fitness      REAL,
    best_genome       TEXT,
    best_generation   INTEGER,
    started_at        INTEGER,
    finished_at       INTEGER,
    PRIMARY KEY (job_id, trial)
);
CREATE INDEX trials_claimable ON trials (status, lease_expires_at);

CREATE TABLE generations (
    job_id         INTEGER NOT NULL,
    trial          INTEGER NOT NULL,
    generation     INTEGER NOT NULL,
    best_fitness   REAL    NOT NULL,
    mean_fitness   REAL    NOT NULL,
    worst_fitness  REAL    NOT NULL,
    diversity      REAL    NOT NULL,
    mode           TEXT    NOT NULL CHECK (mode IN ('explore', 'exploit')),
    p_c            REAL    NOT NULL,
    p_m            REAL    NOT NULL,
    sigma          REAL    NOT NULL,
    best_genome    TEXT    NOT NULL,
    evaluations    INTEGER NOT NULL,
    created_at     INTEGER NOT NULL,
    PRIMARY KEY (job_id, trial, generation),
    FOREIGN KEY (job_id, trial) REFERENCES trials (job_id, trial) ON DELETE CASCADE
);

-- The latest GA state of each trial: enough to resume bit-identically.
CREATE TABLE checkpoints (
    job_id      INTEGER NOT NULL,
    trial       INTEGER NOT NULL,
    generation  INTEGER NOT NULL,
    state       TEXT    NOT NULL,
    PRIMARY KEY (job_id, trial),
    FOREIGN KEY (job_id, trial) REFERENCES trials (job_id, trial) ON DELETE CASCADE
);

-- Every evaluated individual, for jobs with record_evaluations.
CREATE TABLE evaluations (
    job_id      INTEGER NOT NULL,
    trial       INTEGER NOT NULL,
    generation  INTEGER NOT NULL,
    individual  INTEGER NOT NULL,
    genome      TEXT    NOT NULL,
    fitness     REAL    NOT NULL,
    PRIMARY KEY (job_id, trial, generation, individual),
    FOREIGN KEY (job_id, trial) REFERENCES trials (job_id, trial) ON DELETE CASCADE
);
