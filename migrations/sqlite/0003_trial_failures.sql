-- The failure policy (ARCHITECTURE.md, "Failure policy"): a trial counts the claims that
-- ended in an error fatal for it (`failures`), keeps the last reason (`error`), and ends
-- `failed` after too many; a checkpoint says which format wrote it (`format`), so a binary
-- leaves alone one a newer binary wrote.
--
-- A new trial status means a wider CHECK constraint, which SQLite cannot alter. Rebuilding
-- the table is not possible here: sqlx runs every SQLite migration in a transaction, where
-- foreign keys cannot be switched off, and dropping the old table would cascade into every
-- generation row and checkpoint. Widening a CHECK changes nothing stored, so this uses
-- SQLite's documented procedure for such changes (lang_altertable.html, "making other
-- kinds of table schema changes"): edit the table's SQL in sqlite_schema. RESET makes this
-- connection parse the schema again; the ALTER TABLE statements after it bump the schema
-- cookie, so every other connection does too.
PRAGMA writable_schema = ON;
UPDATE sqlite_schema
   SET sql = replace(sql, '''done'', ''cancelled'')', '''done'', ''cancelled'', ''failed'')')
 WHERE type = 'table' AND name = 'trials';
PRAGMA writable_schema = RESET;
-- Claims that ended in an error fatal for the trial, and the last such error.
ALTER TABLE trials ADD COLUMN failures INTEGER NOT NULL DEFAULT 0;
ALTER TABLE trials ADD COLUMN error TEXT;
-- 1: the checkpoints of this and every earlier version (TrialState JSON, packed population).
ALTER TABLE checkpoints ADD COLUMN format INTEGER NOT NULL DEFAULT 1;
