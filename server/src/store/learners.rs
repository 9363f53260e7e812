//! Learner records and their observations.

use super::{Store, StoreError};
use crate::learner::{Bounds, LearnerParams};
use rusqlite::{OptionalExtension, params};

/// A learner's settings as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnerRecord {
    /// The learner's id.
    pub id: String,
    /// Creation time, RFC 3339 UTC.
    pub created_at: String,
    /// Action bounds.
    pub bounds: Bounds,
    /// Hyperparameters and search settings (with the kernel widths in use).
    pub params: LearnerParams,
    /// Whether the widths are fitted to the data (at creation and as observations are told;
    /// `params` then holds the latest fit).
    pub fit_widths: bool,
}

/// Where an observation came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObservationSource {
    /// Given when the learner was created (e.g. demonstrated grasps).
    Prior,
    /// Told after a trial.
    Trial,
}

impl ObservationSource {
    fn as_str(self) -> &'static str {
        match self {
            Self::Prior => "prior",
            Self::Trial => "trial",
        }
    }
}

/// One stored observation.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationRecord {
    /// Position in the learner's sequence, from 0.
    pub seq: i64,
    /// The action.
    pub x: Vec<f64>,
    /// The reward.
    pub reward: f64,
    /// Where it came from.
    pub source: ObservationSource,
    /// When it was stored, RFC 3339 UTC.
    pub created_at: String,
}

fn corrupt(what: impl Into<String>) -> impl FnOnce(serde_json::Error) -> StoreError {
    let what = what.into();
    move |source| StoreError::Corrupt { what, source }
}

fn json<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string(v).expect("plain data serialises")
}

/// The current time as RFC 3339 UTC with milliseconds.
pub fn now_rfc3339() -> String {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let secs = d.as_secs() as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60,
        d.subsec_millis()
    )
}

impl Store {
    /// Stores a new learner with its prior observations in one transaction.
    pub fn insert_learner(
        &self,
        record: &LearnerRecord,
        prior: &[(Vec<f64>, f64)],
    ) -> Result<(), StoreError> {
        let mut conn = self.conn();
        let tx = conn.transaction()?;
        tx.execute(
            "INSERT INTO learners (id, created_at, bounds, params, fit_widths) VALUES (?1, ?2, ?3, ?4, ?5)",
            params![
                record.id,
                record.created_at,
                json(&record.bounds),
                json(&record.params),
                record.fit_widths
            ],
        )?;
        {
            let mut stmt = tx.prepare(
                "INSERT INTO observations (learner_id, seq, x, reward, source, created_at) VALUES (?1, ?2, ?3, ?4, 'prior', ?5)",
            )?;
            for (seq, (x, r)) in prior.iter().enumerate() {
                stmt.execute(params![
                    record.id,
                    seq as i64,
                    json(x),
                    r,
                    record.created_at
                ])?;
            }
        }
        tx.commit()?;
        Ok(())
    }

    /// Appends one observation to a learner and commits it; returns its sequence number.
    pub fn append_observation(
        &self,
        learner_id: &str,
        x: &[f64],
        reward: f64,
        source: ObservationSource,
    ) -> Result<i64, StoreError> {
        self.append_observation_with_params(learner_id, x, reward, source, None)
    }

    /// Like [`append_observation`](Self::append_observation), and when `params` is given
    /// stores them as the learner's settings in the same transaction (hyperparameters refitted
    /// with this observation), so that a restart rebuilds exactly the model that was answered.
    pub fn append_observation_with_params(
        &self,
        learner_id: &str,
        x: &[f64],
        reward: f64,
        source: ObservationSource,
        params: Option<&LearnerParams>,
    ) -> Result<i64, StoreError> {
        let mut conn = self.conn();
        let tx = conn.transaction()?;
        let seq: i64 = tx.query_row(
            "SELECT COALESCE(MAX(seq) + 1, 0) FROM observations WHERE learner_id = ?1",
            params![learner_id],
            |r| r.get(0),
        )?;
        tx.execute(
            "INSERT INTO observations (learner_id, seq, x, reward, source, created_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
            params![learner_id, seq, json(&x), reward, source.as_str(), now_rfc3339()],
        )?;
        if let Some(p) = params {
            tx.execute(
                "UPDATE learners SET params = ?2 WHERE id = ?1",
                params![learner_id, json(p)],
            )?;
        }
        tx.commit()?;
        Ok(seq)
    }

    /// Every learner, oldest first.
    pub fn learners(&self) -> Result<Vec<LearnerRecord>, StoreError> {
        let conn = self.conn();
        let mut stmt = conn.prepare(
            "SELECT id, created_at, bounds, params, fit_widths FROM learners ORDER BY created_at, id",
        )?;
        let rows = stmt.query_map([], |r| {
            Ok((
                r.get::<_, String>(0)?,
                r.get::<_, String>(1)?,
                r.get::<_, String>(2)?,
                r.get::<_, String>(3)?,
                r.get::<_, bool>(4)?,
            ))
        })?;
        let mut out = Vec::new();
        for row in rows {
            let (id, created_at, bounds, params, fit_widths) = row?;
            out.push(LearnerRecord {
                bounds: serde_json::from_str(&bounds)
                    .map_err(corrupt(format!("learners/{id}/bounds")))?,
                params: serde_json::from_str(&params)
                    .map_err(corrupt(format!("learners/{id}/params")))?,
                id,
                created_at,
                fit_widths,
            });
        }
        Ok(out)
    }

    /// The observations of one learner, in sequence order.
    pub fn observations(&self, learner_id: &str) -> Result<Vec<ObservationRecord>, StoreError> {
        let conn = self.conn();
        let mut stmt = conn.prepare(
            "SELECT seq, x, reward, source, created_at FROM observations WHERE learner_id = ?1 ORDER BY seq",
        )?;
        let rows = stmt.query_map(params![learner_id], |r| {
            Ok((
                r.get::<_, i64>(0)?,
                r.get::<_, String>(1)?,
                r.get::<_, f64>(2)?,
                r.get::<_, String>(3)?,
                r.get::<_, String>(4)?,
            ))
        })?;
        let mut out = Vec::new();
        for row in rows {
            let (seq, x, reward, source, created_at) = row?;
            out.push(ObservationRecord {
                seq,
                x: serde_json::from_str(&x)
                    .map_err(corrupt(format!("observations/{learner_id}/{seq}")))?,
                reward,
                source: if source == "prior" {
                    ObservationSource::Prior
                } else {
                    ObservationSource::Trial
                },
                created_at,
            });
        }
        Ok(out)
    }

    /// Deletes a learner and its observations; false when there was none with that id.
    pub fn delete_learner(&self, learner_id: &str) -> Result<bool, StoreError> {
        let n = self
            .conn()
            .execute("DELETE FROM learners WHERE id = ?1", params![learner_id])?;
        Ok(n > 0)
    }

    /// Whether a learner with this id is stored.
    pub fn has_learner(&self, learner_id: &str) -> Result<bool, StoreError> {
        Ok(self
            .conn()
            .query_row(
                "SELECT 1 FROM learners WHERE id = ?1",
                params![learner_id],
                |_| Ok(()),
            )
            .optional()?
            .is_some())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(id: &str) -> LearnerRecord {
        let bounds = Bounds::new(vec![[0.0, 1.0], [-1.0, 1.0]]).unwrap();
        LearnerRecord {
            id: id.into(),
            created_at: now_rfc3339(),
            params: LearnerParams::for_bounds(&bounds),
            bounds,
            fit_widths: false,
        }
    }

    #[test]
    fn learners_and_observations_round_trip_through_a_reopened_file() {
        let dir = tempfile::tempdir().unwrap();
        {
            let store = Store::open(dir.path()).unwrap();
            store
                .insert_learner(&record("a"), &[(vec![0.1, 0.2], 0.5)])
                .unwrap();
            assert_eq!(
                store
                    .append_observation("a", &[0.3, 0.4], 0.7, ObservationSource::Trial)
                    .unwrap(),
                1
            );
        }
        let store = Store::open(dir.path()).unwrap();
        assert_eq!(
            store.schema_version().unwrap(),
            super::super::migrations::SCHEMA_VERSION
        );
        let ls = store.learners().unwrap();
        assert_eq!(
            ls,
            vec![LearnerRecord {
                created_at: ls[0].created_at.clone(),
                ..record("a")
            }]
        );
        let obs = store.observations("a").unwrap();
        assert_eq!(obs.len(), 2);
        assert_eq!(obs[0].source, ObservationSource::Prior);
        assert_eq!(obs[1].x, vec![0.3, 0.4]);
        assert!(store.delete_learner("a").unwrap());
        assert!(store.observations("a").unwrap().is_empty());
        assert!(!store.delete_learner("a").unwrap());
    }

    #[test]
    fn observation_for_unknown_learner_is_refused() {
        let store = Store::in_memory().unwrap();
        assert!(
            store
                .append_observation("nope", &[0.1], 0.5, ObservationSource::Trial)
                .is_err()
        );
    }

    #[test]
    fn timestamps_are_rfc3339() {
        let t = now_rfc3339();
        assert_eq!(t.len(), 24);
        assert!(t.starts_with("20") && t.ends_with('Z'));
    }
}
