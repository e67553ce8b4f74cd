-- Two-objective (Pareto) jobs: each generation's size and hypervolume of the trial's
-- non-dominated set, the trial's latest hypervolume (what /compare compares), and the
-- trial's non-dominated set itself, replaced in the generation write that changed it.
-- Every column is NULL for single-objective jobs; older databases upgrade in place.
ALTER TABLE generations ADD COLUMN front_size INTEGER;
ALTER TABLE generations ADD COLUMN hypervolume REAL;
ALTER TABLE trials ADD COLUMN hypervolume REAL;

CREATE TABLE front_points (
    job_id      INTEGER NOT NULL,
    trial       INTEGER NOT NULL,
    point       INTEGER NOT NULL,
    generation  INTEGER NOT NULL,
    genome      TEXT    NOT NULL,
    fitness     REAL    NOT NULL,
    cost        REAL    NOT NULL,
    PRIMARY KEY (job_id, trial, point),
    FOREIGN KEY (job_id, trial) REFERENCES trials (job_id, trial) ON DELETE CASCADE
);
