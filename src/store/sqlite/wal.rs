//! The SQLite store's WAL checkpoints, off the writers' path: a PASSIVE checkpoint every
//! 500 ms, and a RESTART on the writer connection once the WAL has grown past
//! [`WAL_RESTART_FRAMES`], so that a steady stream of writes cannot grow the file without
//! bound.

use std::sync::Arc;
use std::time::Duration;

use sqlx::{Row, SqlitePool};

use super::writer::{BUSY_TIMEOUT, on_writer};
use crate::store::{Fault, StoreError, rusqlite_fault};

/// Copy the write-ahead log into the database file every 500 ms, off the writers' path.
/// PASSIVE never blocks readers or writers; it stops when the pool is closed.
pub(super) async fn checkpoint_wal(
    pool: SqlitePool,
    write_lock: Arc<tokio::sync::Mutex<rusqlite::Connection>>,
) {
    let mut ticker = tokio::time::interval(Duration::from_millis(500));
    while !pool.is_closed() {
        ticker.tick().await;
        if let Err(error) = checkpoint_once(&pool, &write_lock).await {
            if pool.is_closed() {
                return;
            }
            tracing::warn!(%error, "WAL checkpoint failed");
        }
    }
}

/// WAL frames (4 KiB pages) past which the checkpointer restarts the WAL.
const WAL_RESTART_FRAMES: i64 = 16_384;

/// How long the WAL restart waits for readers to finish, holding the writer connection
/// (the in-process writer lock) meanwhile. Short on purpose: a long read must not stall
/// every write behind it; when readers do not finish in time the restart gives up and the
/// next tick (500 ms later) tries again. Added to it is copying what the PASSIVE
/// checkpoint just before left in the WAL: the frames of the few milliseconds between the
/// two.
pub const WAL_RESTART_WAIT: Duration = Duration::from_millis(50);

/// One checkpoint: PASSIVE (never blocks anyone); and when the WAL has grown past
/// [`WAL_RESTART_FRAMES`] — under a steady stream of writes a PASSIVE checkpoint never
/// catches up with the WAL's end, so SQLite never restarts it and the file grows without
/// bound — a RESTART on the writer connection: it waits for readers, and the next write
/// starts the WAL from its beginning again. The file keeps its size (about 64 MiB plus
/// what half a second of writes adds) and is overwritten in place, where after a TRUNCATE
/// every write would extend the file again.
async fn checkpoint_once(
    pool: &SqlitePool,
    write_lock: &Arc<tokio::sync::Mutex<rusqlite::Connection>>,
) -> Result<(), StoreError> {
    let row = sqlx::query("PRAGMA wal_checkpoint(PASSIVE)")
        .fetch_one(pool)
        .await?;
    let frames: i64 = row.try_get(1)?;
    if frames > WAL_RESTART_FRAMES {
        on_writer(write_lock, move |writer| {
            let started = std::time::Instant::now();
            // The busy handler is what waits for readers: bound it, then restore it for
            // the writes (another process's write transaction may take longer).
            writer.busy_timeout(WAL_RESTART_WAIT)?;
            let restarted = writer.query_row("PRAGMA wal_checkpoint(RESTART)", [], |row| {
                row.get::<_, i64>(0)
            });
            writer.busy_timeout(BUSY_TIMEOUT)?;
            // Busy (a reader outlasted the wait) comes as the first column or an error.
            let busy = match restarted {
                Ok(busy) => busy != 0,
                Err(error) if rusqlite_fault(&error) == Fault::Busy => true,
                Err(error) => return Err(error.into()),
            };
            tracing::debug!(
                frames,
                busy,
                micros = started.elapsed().as_micros() as u64,
                "WAL restart"
            );
            Ok(())
        })
        .await?;
    }
    Ok(())
}
