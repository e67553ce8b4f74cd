//! Fresh, empty databases for one test: a SQLite file in a temporary directory, or a new
//! database on the PostgreSQL server that `EVOJUMP_TEST_POSTGRES` names (set by `.ci/run`
//! from `scripts/pg-test-server start`). Without that variable the PostgreSQL run says
//! "SKIPPED [postgres]".

use super::skip;

/// A database for one test; the SQLite file lives as long as this value.
pub struct Database {
    /// `sqlite` or `postgres`.
    pub name: &'static str,
    pub url: String,
    _dir: tempfile::TempDir,
}

/// A SQLite database in the file `file` of a new temporary directory.
pub fn sqlite(file: &str) -> Database {
    let dir = tempfile::tempdir().expect("temp dir");
    Database {
        name: "sqlite",
        url: format!("sqlite://{}", dir.path().join(file).display()),
        _dir: dir,
    }
}

/// A new database on the `EVOJUMP_TEST_POSTGRES` server, or `None` (reported as skipped:
/// `what` names the run that could not happen).
pub async fn postgres(what: &str) -> Option<Database> {
    let Ok(admin) = std::env::var("EVOJUMP_TEST_POSTGRES") else {
        skip::skipped(
            "postgres",
            what,
            "EVOJUMP_TEST_POSTGRES is not set (scripts/pg-test-server start)",
        );
        return None;
    };
    use sqlx::Connection;
    let name = format!("evojump_{}_{}", std::process::id(), rand::random::<u32>());
    let mut connection = sqlx::PgConnection::connect(&admin)
        .await
        .expect("connect to EVOJUMP_TEST_POSTGRES");
    sqlx::query(&format!("CREATE DATABASE {name}"))
        .execute(&mut connection)
        .await
        .expect("create a test database");
    let base = admin
        .rsplit_once('/')
        .map_or(admin.as_str(), |(base, _)| base);
    Some(Database {
        name: "postgres",
        url: format!("{base}/{name}"),
        _dir: tempfile::tempdir().expect("temp dir"),
    })
}

/// A SQLite database, and a PostgreSQL one when this run can reach a server.
pub async fn every_backend(what: &str) -> Vec<Database> {
    let mut databases = vec![sqlite("evojump.db")];
    databases.extend(postgres(what).await);
    databases
}

/// [`every_backend`] for tests outside an async runtime.
pub fn every_backend_blocking(what: &str) -> Vec<Database> {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("runtime")
        .block_on(every_backend(what))
}
