//! Hosted demonstrations: uploaded files, each with the grasp skill learned from it.

use crate::motion::formats::{self, DemonstrationError, DemonstrationFormat};
use crate::motion::{
    BarrettHand, Demonstration, DmpParams, FitError, GraspSkill, MotionError, fit_error,
};
use crate::store::{DemonstrationRecord, Store, StoreError, now_rfc3339};
use std::collections::BTreeMap;
use std::sync::{Arc, RwLock};

super::id::typed_id!(
    /// A demonstration's id: 1 to 64 characters from `[A-Za-z0-9_-]`.
    DemonstrationId,
    DemonstrationLabError,
    DemonstrationLabError::NotFound
);

/// Why a demonstration operation failed.
#[derive(Debug, thiserror::Error)]
pub enum DemonstrationLabError {
    /// No demonstration has this id.
    #[error("no demonstration with id {0:?}")]
    NotFound(String),
    /// The file name does not say which format the file is in.
    #[error("file name {0:?} does not end in .csv, .json or .c3d")]
    UnknownFormat(String),
    /// The file could not be read; nothing was stored.
    #[error(transparent)]
    BadFile(#[from] DemonstrationError),
    /// No skill could be learned from the file; nothing was stored.
    #[error(transparent)]
    Motion(#[from] MotionError),
    /// The store failed; nothing was acknowledged.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// One hosted demonstration: its record (without the file bytes), samples, skill and fit.
#[derive(Debug, Clone)]
pub struct DemonstrationView {
    /// Id, upload time, file name and format (content left empty).
    pub record: DemonstrationRecord,
    /// The parsed samples.
    pub demonstration: Arc<Demonstration>,
    /// The skill learned from them.
    pub skill: Arc<GraspSkill>,
    /// How well the skill reproduces the demonstration.
    pub fit: FitError,
}

/// The hosted demonstrations.
pub struct Demonstrations {
    store: Arc<Store>,
    hosted: RwLock<BTreeMap<DemonstrationId, DemonstrationView>>,
}

/// Parses and learns one file (the part of an upload that needs no store).
fn learn(
    file_name: &str,
    content: &[u8],
) -> Result<
    (
        DemonstrationFormat,
        Arc<Demonstration>,
        Arc<GraspSkill>,
        FitError,
    ),
    DemonstrationLabError,
> {
    let format = DemonstrationFormat::from_file_name(file_name)
        .ok_or_else(|| DemonstrationLabError::UnknownFormat(file_name.to_owned()))?;
    let hand = BarrettHand::default();
    let demo = formats::parse(format, content, &hand)?;
    let skill = GraspSkill::learn(&demo, &DmpParams::default())?;
    let fit = fit_error(&skill, &demo, &hand)?;
    Ok((format, Arc::new(demo), Arc::new(skill), fit))
}

fn format_name(f: DemonstrationFormat) -> &'static str {
    match f {
        DemonstrationFormat::Csv => "csv",
        DemonstrationFormat::Json => "json",
        DemonstrationFormat::C3d => "c3d",
    }
}

impl Demonstrations {
    /// Relearns every stored demonstration.
    pub fn load(store: Arc<Store>) -> Result<Self, DemonstrationLabError> {
        let mut hosted = BTreeMap::new();
        for mut record in store.demonstrations()? {
            let (_, demonstration, skill, fit) = learn(&record.file_name, &record.content)?;
            record.content = Vec::new();
            hosted.insert(
                DemonstrationId::from_stored(record.id.clone()),
                DemonstrationView {
                    record,
                    demonstration,
                    skill,
                    fit,
                },
            );
        }
        Ok(Self {
            store,
            hosted: RwLock::new(hosted),
        })
    }

    /// Parses `content` (format from `file_name`), learns its skill and stores the file; a file
    /// that cannot be read or learned from is refused and nothing is stored.
    pub fn upload(
        &self,
        file_name: &str,
        content: Vec<u8>,
    ) -> Result<(DemonstrationId, DemonstrationView), DemonstrationLabError> {
        let (format, demonstration, skill, fit) = learn(file_name, &content)?;
        let id = DemonstrationId::random();
        let mut record = DemonstrationRecord {
            id: id.to_string(),
            created_at: now_rfc3339(),
            file_name: file_name.to_owned(),
            format: format_name(format).to_owned(),
            content,
        };
        self.store.insert_demonstration(&record)?;
        record.content = Vec::new();
        let view = DemonstrationView {
            record,
            demonstration,
            skill,
            fit,
        };
        self.hosted
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .insert(id.clone(), view.clone());
        Ok((id, view))
    }

    /// One demonstration.
    pub fn view(&self, id: &DemonstrationId) -> Result<DemonstrationView, DemonstrationLabError> {
        self.hosted
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .get(id)
            .cloned()
            .ok_or_else(|| DemonstrationLabError::NotFound(id.to_string()))
    }

    /// Every demonstration, oldest first.
    pub fn list(&self) -> Vec<DemonstrationView> {
        let mut all: Vec<DemonstrationView> = self
            .hosted
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .values()
            .cloned()
            .collect();
        all.sort_by(|a, b| {
            (&a.record.created_at, &a.record.id).cmp(&(&b.record.created_at, &b.record.id))
        });
        all
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn broken_upload_stores_nothing_and_good_one_survives_a_reload() {
        let store = Arc::new(Store::in_memory().unwrap());
        let demos = Demonstrations::load(store.clone()).unwrap();
        let err = demos
            .upload("bad.csv", b"t,px,py,pz\n0,0,x,0\n".to_vec())
            .unwrap_err();
        assert!(matches!(err, DemonstrationLabError::BadFile(_)), "{err}");
        assert!(demos.upload("notes.txt", b"hello".to_vec()).is_err());
        assert!(store.demonstrations().unwrap().is_empty());
        let csv = crate::motion::generator::reach_to_grasp_csv();
        let (id, view) = demos.upload("reach.csv", csv.into_bytes()).unwrap();
        assert!(view.fit.position_rmse < 5e-3);
        let again = Demonstrations::load(store).unwrap();
        assert_eq!(again.view(&id).unwrap().fit, view.fit);
    }
}
