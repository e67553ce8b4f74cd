-- no-transaction
-- The failure policy (ARCHITECTURE.md, "Failure policy"): a trial counts the claims that
-- ended in an error fatal for it (`failures`), keeps the last reason (`error`), and ends
-- `failed` after too many; a checkpoint says which format wrote it (`format`), so a binary
-- leaves alone one a newer binary wrote.
--
-- SQLite cannot change a CHECK constraint in place: the trials table is rebuilt (SQLite's
-- documented procedure: foreign keys off, new table, copy, drop, rename, check, on again).
-- Foreign keys can only be switched outside a transaction, hence `no-transaction` above
-- and the explicit BEGIN/COMMIT: dropping the old table with foreign keys on would cascade
-- into every generation row and checkpoint.
PRAGMA foreign_keys = OFF;
BEGIN;
CREATE TABLE trials_with_failures (
    job_id            INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    trial             INTEGER NOT NULL,
    status            TEXT    NOT NULL DEFAULT 'pending'
                      CHECK (status IN ('pending', 'running', 'done', 'cancelled', 'failed')),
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
    -- Claims that ended in an error fatal for the trial, and the last such error.
    failures          INTEGER NOT NULL DEFAULT 0,
    error             TEXT,
    PRIMARY KEY (job_id, trial)
);
INSERT INTO trials_with_failures (job_id, trial, status, lease_owner, lease_expires_at,
    attempt, generations_done, evaluations, best_fitness, best_genome, best_generation,
    started_at, finished_at)
    SELECT job_id, trial, status, lease_owner, lease_expires_at, attempt, generations_done,
           evaluations, best_fitness, best_genome, best_generation, started_at, finished_at
    FROM trials;
DROP TABLE trials;
ALTER TABLE trials_with_failures RENAME TO trials;
CREATE INDEX trials_claimable ON trials (status);
-- 1: the checkpoints of this and every earlier version (TrialState JSON, packed population).
ALTER TABLE checkpoints ADD COLUMN format INTEGER NOT NULL DEFAULT 1;
COMMIT;
PRAGMA foreign_keys = ON;
