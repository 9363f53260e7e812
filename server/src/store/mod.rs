//! Durable state in an embedded SQLite database: learners and their observations,
//! demonstrations, grasp sessions with their runs and trials.
//!
//! Every write is one transaction, committed (WAL, `synchronous = FULL`) before the call
//! returns, so whatever the server acknowledged survives a kill at any moment.

mod demonstrations;
mod learners;
mod migrations;
mod sessions;

pub use demonstrations::DemonstrationRecord;
pub use learners::{LearnerRecord, ObservationRecord, ObservationSource, now_rfc3339};
pub use sessions::{RunRecord, SessionRecord, TrialRow};

use std::path::Path;
use std::sync::{Mutex, MutexGuard};

/// A storage failure: the database could not be opened, read or written.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// SQLite reported an error.
    #[error("database error: {0}")]
    Sqlite(#[from] rusqlite::Error),
    /// A stored JSON column could not be decoded (the file was edited or corrupted).
    #[error("stored record {what} is corrupt: {source}")]
    Corrupt {
        /// Which record.
        what: String,
        /// The decoding error.
        source: serde_json::Error,
    },
    /// The data directory could not be created.
    #[error("cannot create data directory {path}: {source}")]
    DataDir {
        /// The directory.
        path: String,
        /// The IO error.
        source: std::io::Error,
    },
    /// The database was written by a newer GraspLab.
    #[error("database schema version {found} is newer than this build's {supported}")]
    TooNew {
        /// Version in the file.
        found: i64,
        /// Newest version this build knows.
        supported: i64,
    },
}

/// The database handle. One connection behind a mutex: writes are short and serialised.
#[derive(Debug)]
pub struct Store {
    conn: Mutex<rusqlite::Connection>,
    data_dir: Option<std::path::PathBuf>,
}

/// File name of the database inside the data directory.
pub const DB_FILE: &str = "grasplab.sqlite3";

impl Store {
    /// Opens (creating if needed) the database in `data_dir` and migrates it to this build's
    /// schema.
    pub fn open(data_dir: &Path) -> Result<Self, StoreError> {
        std::fs::create_dir_all(data_dir).map_err(|source| StoreError::DataDir {
            path: data_dir.display().to_string(),
            source,
        })?;
        let conn = rusqlite::Connection::open(data_dir.join(DB_FILE))?;
        let mut store = Self::setup(conn)?;
        store.data_dir = Some(data_dir.to_path_buf());
        Ok(store)
    }

    /// The data directory of a database opened from one (none in memory): where the files
    /// that belong with the database, such as session recordings, go.
    pub fn data_dir(&self) -> Option<&Path> {
        self.data_dir.as_deref()
    }

    /// An in-memory database, for tests.
    pub fn in_memory() -> Result<Self, StoreError> {
        Self::setup(rusqlite::Connection::open_in_memory()?)
    }

    fn setup(mut conn: rusqlite::Connection) -> Result<Self, StoreError> {
        conn.pragma_update(None, "journal_mode", "WAL")?;
        conn.pragma_update(None, "synchronous", "FULL")?;
        conn.pragma_update(None, "foreign_keys", "ON")?;
        conn.busy_timeout(std::time::Duration::from_secs(5))?;
        migrations::migrate(&mut conn)?;
        Ok(Self {
            conn: Mutex::new(conn),
            data_dir: None,
        })
    }

    fn conn(&self) -> MutexGuard<'_, rusqlite::Connection> {
        // A panic while holding the lock cannot leave a half-written transaction (SQLite rolls
        // it back), so the connection stays usable.
        self.conn.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The schema version of the open database.
    pub fn schema_version(&self) -> Result<i64, StoreError> {
        Ok(self
            .conn()
            .pragma_query_value(None, "user_version", |r| r.get(0))?)
    }
}
