-- The failure policy (ARCHITECTURE.md, "Failure policy"): a trial counts the claims that
-- ended in an error fatal for it (`failures`), keeps the last reason (`error`), and ends
-- `failed` after too many; a checkpoint says which format wrote it (`format`), so a binary
-- leaves alone one a newer binary wrote. (Numbered like SQLite's for the same change.)
ALTER TABLE trials DROP CONSTRAINT trials_status_check;
ALTER TABLE trials ADD CONSTRAINT trials_status_check
    CHECK (status IN ('pending', 'running', 'done', 'cancelled', 'failed'));
ALTER TABLE trials ADD COLUMN failures BIGINT NOT NULL DEFAULT 0, ADD COLUMN error TEXT;
-- 1: the checkpoints of this and every earlier version (TrialState JSON, packed population).
ALTER TABLE checkpoints ADD COLUMN format BIGINT NOT NULL DEFAULT 1;
