//! Versioned schema migrations, tracked in SQLite's `user_version`.

use super::StoreError;

/// The migrations, in order: entry i takes the schema from version i to i + 1.
const MIGRATIONS: &[&str] = &[
    // 1: learners and their observations.
    "CREATE TABLE learners (
        id          TEXT PRIMARY KEY,
        created_at  TEXT NOT NULL,
        bounds      TEXT NOT NULL,
        params      TEXT NOT NULL,
        fit_widths  INTEGER NOT NULL
    );
    CREATE TABLE observations (
        learner_id  TEXT NOT NULL REFERENCES learners(id) ON DELETE CASCADE,
        seq         INTEGER NOT NULL,
        x           TEXT NOT NULL,
        reward      REAL NOT NULL,
        source      TEXT NOT NULL CHECK (source IN ('prior', 'trial')),
        created_at  TEXT NOT NULL,
        PRIMARY KEY (learner_id, seq)
    );",
    // 2: uploaded grasp demonstrations (the file as sent; the DMP is relearned on load).
    "CREATE TABLE demonstrations (
        id          TEXT PRIMARY KEY,
        created_at  TEXT NOT NULL,
        file_name   TEXT NOT NULL,
        format      TEXT NOT NULL CHECK (format IN ('csv', 'json', 'c3d')),
        content     BLOB NOT NULL
    );",
    // 3: grasp sessions, their background runs, their trials, and each trial's trajectories
    // apart from the trial list.
    "CREATE TABLE sessions (
        id          TEXT PRIMARY KEY,
        created_at  TEXT NOT NULL,
        scene       TEXT NOT NULL,
        backend     TEXT NOT NULL,
        seed        INTEGER NOT NULL,
        learner_id  TEXT NOT NULL,
        settings    TEXT NOT NULL
    );
    CREATE TABLE session_runs (
        id          TEXT PRIMARY KEY,
        session_id  TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
        requested   INTEGER NOT NULL,
        state       TEXT NOT NULL
                    CHECK (state IN ('running', 'finished', 'stopped', 'interrupted', 'failed')),
        started_at  TEXT NOT NULL,
        ended_at    TEXT,
        error       TEXT
    );
    CREATE TABLE session_trials (
        session_id  TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
        n           INTEGER NOT NULL,
        run_id      TEXT,
        reward      REAL NOT NULL,
        created_at  TEXT NOT NULL,
        summary     TEXT NOT NULL,
        PRIMARY KEY (session_id, n)
    );
    CREATE INDEX session_trials_run ON session_trials(run_id);
    CREATE TABLE trial_trajectories (
        session_id  TEXT NOT NULL,
        n           INTEGER NOT NULL,
        encoding    TEXT NOT NULL,
        content     BLOB NOT NULL,
        PRIMARY KEY (session_id, n),
        FOREIGN KEY (session_id, n) REFERENCES session_trials(session_id, n) ON DELETE CASCADE
    );",
];

/// Newest schema version this build knows.
pub const SCHEMA_VERSION: i64 = MIGRATIONS.len() as i64;

/// Applies every migration the database has not seen, each in its own transaction.
pub fn migrate(conn: &mut rusqlite::Connection) -> Result<(), StoreError> {
    let current: i64 = conn.pragma_query_value(None, "user_version", |r| r.get(0))?;
    if current > SCHEMA_VERSION {
        return Err(StoreError::TooNew {
            found: current,
            supported: SCHEMA_VERSION,
        });
    }
    for (i, sql) in MIGRATIONS.iter().enumerate().skip(current as usize) {
        let tx = conn.transaction()?;
        tx.execute_batch(sql)?;
        tx.pragma_update(None, "user_version", (i + 1) as i64)?;
        tx.commit()?;
    }
    Ok(())
}
