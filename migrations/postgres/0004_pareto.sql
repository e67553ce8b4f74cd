-- Two-objective (Pareto) jobs: each generation's size and hypervolume of the trial's
-- non-dominated set, the trial's latest hypervolume (what /compare compares), and the
-- trial's non-dominated set itself, replaced in the generation write that changed it.
-- Every column is NULL for single-objective jobs; older databases upgrade in place.
-- (Numbered like SQLite's for the same change.)
ALTER TABLE generations ADD COLUMN front_size BIGINT, ADD COLUMN hypervolume DOUBLE PRECISION;
ALTER TABLE trials ADD COLUMN hypervolume DOUBLE PRECISION;

CREATE TABLE front_points (
    job_id      BIGINT           NOT NULL,
    trial       BIGINT           NOT NULL,
    point       BIGINT           NOT NULL,
    generation  BIGINT           NOT NULL,
    genome      TEXT             NOT NULL,
    fitness     DOUBLE PRECISION NOT NULL,
    cost        DOUBLE PRECISION NOT NULL,
    PRIMARY KEY (job_id, trial, point),
    FOREIGN KEY (job_id, trial) REFERENCES trials (job_id, trial) ON DELETE CASCADE
);
