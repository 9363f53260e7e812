//! Grasp sessions, their runs and their trials; a trial's trajectories live in a table of their
//! own so that listing trials never reads them.

use super::{Store, StoreError};
use rusqlite::{OptionalExtension, params};

/// A session's settings as stored. `settings` is the session layer's JSON of the learner and
/// demonstration options; the store does not read it.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionRecord {
    /// The session's id.
    pub id: String,
    /// Creation time, RFC 3339 UTC.
    pub created_at: String,
    /// The scene's name.
    pub scene: String,
    /// The robot backend (`sim`).
    pub backend: String,
    /// The session's seed (placements and sensor noise of its trials derive from it).
    pub seed: u64,
    /// The hosted learner the session tells.
    pub learner_id: String,
    /// The session layer's options, JSON.
    pub settings: String,
}

/// A background run of trials as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// The run's id.
    pub id: String,
    /// The session it belongs to.
    pub session_id: String,
    /// Trials asked for.
    pub requested: u32,
    /// `running`, `finished`, `stopped`, `interrupted` (the server died during it) or `failed`.
    pub state: String,
    /// Start time, RFC 3339 UTC.
    pub started_at: String,
    /// End time, RFC 3339 UTC, once it ended.
    pub ended_at: Option<String>,
    /// Why it failed, when it did.
    pub error: Option<String>,
}

/// One committed trial: the columns the store indexes and the session layer's JSON summary.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialRow {
    /// The session.
    pub session_id: String,
    /// The trial's number in the session, from 1.
    pub n: u32,
    /// The run it belonged to, if any.
    pub run_id: Option<String>,
    /// Its reward in [0, 1].
    pub reward: f64,
    /// When it was committed, RFC 3339 UTC.
    pub created_at: String,
    /// The session layer's summary of the trial, JSON.
    pub summary: String,
}

/// The states a run can be left in when the server stops; every `running` run found at start-up
/// was cut off by a crash.
const RUNNING: &str = "running";

impl Store {
    /// Stores a new session and commits it.
    pub fn insert_session(&self, r: &SessionRecord) -> Result<(), StoreError> {
        self.conn().execute(
            "INSERT INTO sessions (id, created_at, scene, backend, seed, learner_id, settings) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
            params![r.id, r.created_at, r.scene, r.backend, r.seed as i64, r.learner_id, r.settings],
        )?;
        Ok(())
    }

    /// Every session, oldest first.
    pub fn sessions(&self) -> Result<Vec<SessionRecord>, StoreError> {
        let conn = self.conn();
        let mut stmt = conn.prepare(
            "SELECT id, created_at, scene, backend, seed, learner_id, settings FROM sessions ORDER BY created_at, id",
        )?;
        let rows = stmt.query_map([], |r| {
            Ok(SessionRecord {
                id: r.get(0)?,
                created_at: r.get(1)?,
                scene: r.get(2)?,
                backend: r.get(3)?,
                // Seeds are stored as SQLite's signed integers; the cast round-trips every u64.
                seed: r.get::<_, i64>(4)? as u64,
                learner_id: r.get(5)?,
                settings: r.get(6)?,
            })
        })?;
        Ok(rows.collect::<Result<_, _>>()?)
    }

    /// Deletes a session with its runs, trials and trajectories; false when there was none.
    pub fn delete_session(&self, session_id: &str) -> Result<bool, StoreError> {
        let n = self
            .conn()
            .execute("DELETE FROM sessions WHERE id = ?1", params![session_id])?;
        Ok(n > 0)
    }

    /// Stores a new run and commits it.
    pub fn insert_run(&self, r: &RunRecord) -> Result<(), StoreError> {
        self.conn().execute(
            "INSERT INTO session_runs (id, session_id, requested, state, started_at, ended_at, error) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
            params![r.id, r.session_id, r.requested, r.state, r.started_at, r.ended_at, r.error],
        )?;
        Ok(())
    }

    /// Records how a run ended.
    pub fn end_run(
        &self,
        run_id: &str,
        state: &str,
        ended_at: &str,
        error: Option<&str>,
    ) -> Result<(), StoreError> {
        self.conn().execute(
            "UPDATE session_runs SET state = ?2, ended_at = ?3, error = ?4 WHERE id = ?1",
            params![run_id, state, ended_at, error],
        )?;
        Ok(())
    }

    /// Marks every run still `running` as `interrupted` (call at start-up, before any run
    /// starts); returns how many there were.
    pub fn interrupt_running_runs(&self, ended_at: &str) -> Result<usize, StoreError> {
        Ok(self.conn().execute(
            "UPDATE session_runs SET state = 'interrupted', ended_at = ?1 WHERE state = ?2",
            params![ended_at, RUNNING],
        )?)
    }

    /// The runs of a session, oldest first.
    pub fn runs(&self, session_id: &str) -> Result<Vec<RunRecord>, StoreError> {
        let conn = self.conn();
        let mut stmt = conn.prepare(
            "SELECT id, session_id, requested, state, started_at, ended_at, error FROM session_runs WHERE session_id = ?1 ORDER BY started_at, id",
        )?;
        let rows = stmt.query_map(params![session_id], |r| {
            Ok(RunRecord {
                id: r.get(0)?,
                session_id: r.get(1)?,
                requested: r.get(2)?,
                state: r.get(3)?,
                started_at: r.get(4)?,
                ended_at: r.get(5)?,
                error: r.get(6)?,
            })
        })?;
        Ok(rows.collect::<Result<_, _>>()?)
    }

    /// Commits a trial and its encoded trajectories in one transaction.
    pub fn insert_trial(
        &self,
        row: &TrialRow,
        trajectories_encoding: &str,
        trajectories: &[u8],
    ) -> Result<(), StoreError> {
        let mut conn = self.conn();
        let tx = conn.transaction()?;
        tx.execute(
            "INSERT INTO session_trials (session_id, n, run_id, reward, created_at, summary) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
            params![row.session_id, row.n, row.run_id, row.reward, row.created_at, row.summary],
        )?;
        tx.execute(
            "INSERT INTO trial_trajectories (session_id, n, encoding, content) VALUES (?1, ?2, ?3, ?4)",
            params![row.session_id, row.n, trajectories_encoding, trajectories],
        )?;
        tx.commit()?;
        Ok(())
    }

    /// Replaces a committed trial's reward and summary (the operator's reward entered) and
    /// commits; false when there is no such trial.
    pub fn update_trial(
        &self,
        session_id: &str,
        n: u32,
        reward: f64,
        summary: &str,
    ) -> Result<bool, StoreError> {
        let changed = self.conn().execute(
            "UPDATE session_trials SET reward = ?3, summary = ?4 WHERE session_id = ?1 AND n = ?2",
            params![session_id, n, reward, summary],
        )?;
        Ok(changed == 1)
    }

    /// Number of committed trials of a session.
    pub fn trial_count(&self, session_id: &str) -> Result<u32, StoreError> {
        Ok(self.conn().query_row(
            "SELECT COUNT(*) FROM session_trials WHERE session_id = ?1",
            params![session_id],
            |r| r.get(0),
        )?)
    }

    /// Trials of a session in order, `limit` of them after skipping `offset`.
    pub fn trials(
        &self,
        session_id: &str,
        offset: u32,
        limit: u32,
    ) -> Result<Vec<TrialRow>, StoreError> {
        let conn = self.conn();
        let mut stmt = conn.prepare(
            "SELECT session_id, n, run_id, reward, created_at, summary FROM session_trials WHERE session_id = ?1 ORDER BY n LIMIT ?2 OFFSET ?3",
        )?;
        let rows = stmt.query_map(params![session_id, limit, offset], trial_row)?;
        Ok(rows.collect::<Result<_, _>>()?)
    }

    /// Number of trials a run committed.
    pub fn run_trial_count(&self, run_id: &str) -> Result<u32, StoreError> {
        Ok(self.conn().query_row(
            "SELECT COUNT(*) FROM session_trials WHERE run_id = ?1",
            params![run_id],
            |r| r.get(0),
        )?)
    }

    /// One trial with its trajectories' encoding and bytes.
    pub fn trial(
        &self,
        session_id: &str,
        n: u32,
    ) -> Result<Option<(TrialRow, String, Vec<u8>)>, StoreError> {
        let conn = self.conn();
        let row = conn
            .query_row(
                "SELECT session_id, n, run_id, reward, created_at, summary FROM session_trials WHERE session_id = ?1 AND n = ?2",
                params![session_id, n],
                trial_row,
            )
            .optional()?;
        let Some(row) = row else { return Ok(None) };
        let (encoding, content) = conn.query_row(
            "SELECT encoding, content FROM trial_trajectories WHERE session_id = ?1 AND n = ?2",
            params![session_id, n],
            |r| Ok((r.get::<_, String>(0)?, r.get::<_, Vec<u8>>(1)?)),
        )?;
        Ok(Some((row, encoding, content)))
    }
}

fn trial_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<TrialRow> {
    Ok(TrialRow {
        session_id: r.get(0)?,
        n: r.get(1)?,
        run_id: r.get(2)?,
        reward: r.get(3)?,
        created_at: r.get(4)?,
        summary: r.get(5)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn session(id: &str) -> SessionRecord {
        SessionRecord {
            id: id.into(),
            created_at: "2026-12-16T00:00:00.000Z".into(),
            scene: "wooden-box".into(),
            backend: "sim".into(),
            seed: u64::MAX,
            learner_id: "l1".into(),
            settings: "{}".into(),
        }
    }

    fn trial(n: u32, run: Option<&str>) -> TrialRow {
        TrialRow {
            session_id: "s1".into(),
            n,
            run_id: run.map(str::to_owned),
            reward: 0.5,
            created_at: "2026-12-16T00:00:01.000Z".into(),
            summary: format!("{{\"n\":{n}}}"),
        }
    }

    #[test]
    fn trials_and_runs_survive_a_reopen_and_running_runs_become_interrupted() {
        let dir = tempfile::tempdir().unwrap();
        {
            let store = Store::open(dir.path()).unwrap();
            store.insert_session(&session("s1")).unwrap();
            store
                .insert_run(&RunRecord {
                    id: "r1".into(),
                    session_id: "s1".into(),
                    requested: 5,
                    state: "running".into(),
                    started_at: "2026-12-16T00:00:00.500Z".into(),
                    ended_at: None,
                    error: None,
                })
                .unwrap();
            store.insert_trial(&trial(1, None), "json", b"[1]").unwrap();
            store
                .insert_trial(&trial(2, Some("r1")), "json", b"[2]")
                .unwrap();
            assert!(
                store.insert_trial(&trial(2, None), "json", b"[]").is_err(),
                "a trial number is used once"
            );
        }
        let store = Store::open(dir.path()).unwrap();
        assert_eq!(store.sessions().unwrap(), vec![session("s1")]);
        assert_eq!(store.interrupt_running_runs("later").unwrap(), 1);
        assert_eq!(store.runs("s1").unwrap()[0].state, "interrupted");
        assert_eq!(store.trial_count("s1").unwrap(), 2);
        assert_eq!(store.run_trial_count("r1").unwrap(), 1);
        assert_eq!(
            store.trials("s1", 1, 10).unwrap(),
            vec![trial(2, Some("r1"))]
        );
        let (row, encoding, bytes) = store.trial("s1", 2).unwrap().unwrap();
        assert_eq!(
            (row, encoding.as_str(), bytes.as_slice()),
            (trial(2, Some("r1")), "json", &b"[2]"[..])
        );
        assert!(store.trial("s1", 3).unwrap().is_none());
        assert!(store.delete_session("s1").unwrap());
        assert_eq!(store.trial_count("s1").unwrap(), 0);
        assert!(store.runs("s1").unwrap().is_empty());
    }
}
