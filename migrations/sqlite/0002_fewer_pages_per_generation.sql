-- Fewer pages written per generation (each generation's transaction is one WAL frame per
-- page it touches):
-- 1. A trial's lease expiry changes with every generation; indexing it moved the trial's
--    index entry every time. Claims filter on status first, and the running trials of a
--    database are few, so the index on status alone serves them as well.
DROP INDEX trials_claimable;
CREATE INDEX trials_claimable ON trials (status);

-- 2. Generation rows keyed by their primary key itself (WITHOUT ROWID): one b-tree instead
--    of a rowid table plus a separate unique index.
CREATE TABLE generations_by_key (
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
) WITHOUT ROWID;
INSERT INTO generations_by_key
    SELECT job_id, trial, generation, best_fitness, mean_fitness, worst_fitness, diversity,
           mode, p_c, p_m, sigma, best_genome, evaluations, created_at
    FROM generations;
DROP TABLE generations;
ALTER TABLE generations_by_key RENAME TO generations;
