//! Uploaded demonstration files, stored as sent.

use super::{Store, StoreError};
use rusqlite::params;

/// A stored demonstration file.
#[derive(Debug, Clone, PartialEq)]
pub struct DemonstrationRecord {
    /// The demonstration's id.
    pub id: String,
    /// Upload time, RFC 3339 UTC.
    pub created_at: String,
    /// The file name given by the client.
    pub file_name: String,
    /// `csv`, `json` or `c3d`.
    pub format: String,
    /// The file's bytes.
    pub content: Vec<u8>,
}

impl Store {
    /// Stores a demonstration file and commits it.
    pub fn insert_demonstration(&self, record: &DemonstrationRecord) -> Result<(), StoreError> {
        self.conn().execute(
            "INSERT INTO demonstrations (id, created_at, file_name, format, content) VALUES (?1, ?2, ?3, ?4, ?5)",
            params![record.id, record.created_at, record.file_name, record.format, record.content],
        )?;
        Ok(())
    }

    /// Every stored demonstration, oldest first.
    pub fn demonstrations(&self) -> Result<Vec<DemonstrationRecord>, StoreError> {
        let conn = self.conn();
        let mut stmt = conn.prepare(
            "SELECT id, created_at, file_name, format, content FROM demonstrations ORDER BY created_at, id",
        )?;
        let rows = stmt.query_map([], |r| {
            Ok(DemonstrationRecord {
                id: r.get(0)?,
                created_at: r.get(1)?,
                file_name: r.get(2)?,
                format: r.get(3)?,
                content: r.get(4)?,
            })
        })?;
        Ok(rows.collect::<Result<_, _>>()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demonstrations_round_trip() {
        let store = Store::in_memory().unwrap();
        let record = DemonstrationRecord {
            id: "d1".into(),
            created_at: "2026-12-12T00:00:00.000Z".into(),
            file_name: "reach.csv".into(),
            format: "csv".into(),
            content: b"t,px,py,pz\n".to_vec(),
        };
        store.insert_demonstration(&record).unwrap();
        assert_eq!(store.demonstrations().unwrap(), vec![record]);
    }
}
