//! Hosted CGB learners: created, asked, told and deleted by id, persisted in the store.

use crate::learner::{
    Bounds, Landscape, Learner, LearnerError, LearnerParams, Observation, Suggestion, WidthFit,
    landscape,
};
use crate::store::{
    LearnerRecord, ObservationRecord, ObservationSource, Store, StoreError, now_rfc3339,
};
use std::collections::BTreeMap;
use std::sync::{Arc, RwLock};

super::id::typed_id!(
    /// A learner's id: 1 to 64 characters from `[A-Za-z0-9_-]`.
    LearnerId,
    LabError,
    LabError::NotFound
);

/// Why a lab operation failed.
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    /// No learner has this id.
    #[error("no learner with id {0:?}")]
    NotFound(String),
    /// The input was refused by the learner; nothing changed.
    #[error(transparent)]
    Invalid(#[from] LearnerError),
    /// The store failed; nothing was acknowledged.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// What a new learner is made of. Unset hyperparameters take the learner's defaults.
#[derive(Debug, Clone, Default)]
pub struct CreateLearner {
    /// One `[lo, hi]` per dimension.
    pub bounds: Vec<[f64; 2]>,
    /// σ_a (default 0.75).
    pub signal_std: Option<f64>,
    /// σ_s (default 0.1).
    pub noise_std: Option<f64>,
    /// Kernel widths in input units (default 15 % of each range).
    pub kernel_widths: Option<Vec<f64>>,
    /// Prior observations (demonstrated grasps with rewards).
    pub initial: Vec<Observation>,
    /// Fit the kernel widths to the data by maximum marginal likelihood: to the initial data
    /// at creation, and again as observations are told ([`REFIT_EVERY_TELL_UP_TO`]).
    pub fit_widths: bool,
}

/// A read-only view of one hosted learner.
#[derive(Debug, Clone)]
pub struct LearnerView {
    /// Settings as stored.
    pub record: LearnerRecord,
    /// Observations as stored, in order.
    pub observations: Vec<ObservationRecord>,
    /// Index into `observations` of the best one (highest posterior mean), with that mean.
    pub best: Option<(usize, f64)>,
}

struct Hosted {
    record: LearnerRecord,
    learner: Learner,
    observations: Vec<ObservationRecord>,
}

impl Hosted {
    fn view(&self) -> LearnerView {
        LearnerView {
            record: self.record.clone(),
            observations: self.observations.clone(),
            best: self.learner.best().map(|(i, _, mean)| (i, mean)),
        }
    }
}

/// A learner whose widths are fitted refits them after every tell while it holds at most this
/// many observations, then once more at [`LAST_REFIT`]. A fit costs O(N³) per likelihood
/// evaluation, a few hundred of them, and holds the learner's lock (asks wait): one tell of a
/// 6-D learner over HTTP took 2.9 / 19 / 123 / 217 ms with the refit at N = 16 / 50 / 100 / 128
/// against 1.0–1.7 ms without (one run each, loopback, this 2-core machine idle), so a session's
/// 40–100 observations cost a tenth of a second per trial.
pub const REFIT_EVERY_TELL_UP_TO: usize = 128;
/// The last refit (1.4 s in the same measurement; at 512 it took 8.4 s, too long to hold a
/// learner's lock); beyond it the widths stay as fitted there.
pub const LAST_REFIT: usize = 256;

/// Whether a learner with fitted widths refits them when it reaches `n` observations.
fn refits_at(n: usize) -> bool {
    n >= 2 && (n <= REFIT_EVERY_TELL_UP_TO || n == LAST_REFIT)
}

/// The hosted learners. Reads of one learner run concurrently; a tell waits for asks in flight.
pub struct Learners {
    store: Arc<Store>,
    hosted: RwLock<BTreeMap<LearnerId, Arc<RwLock<Hosted>>>>,
}

impl Learners {
    /// Rebuilds every stored learner from its settings and observations.
    pub fn load(store: Arc<Store>) -> Result<Self, LabError> {
        let mut hosted = BTreeMap::new();
        for record in store.learners()? {
            let observations = store.observations(&record.id)?;
            let learner = Learner::with_observations(
                record.bounds.clone(),
                record.params.clone(),
                observations
                    .iter()
                    .map(|o| Observation {
                        x: o.x.clone(),
                        reward: o.reward,
                    })
                    .collect(),
            )?;
            hosted.insert(
                LearnerId::from_stored(record.id.clone()),
                Arc::new(RwLock::new(Hosted {
                    record,
                    learner,
                    observations,
                })),
            );
        }
        Ok(Self {
            store,
            hosted: RwLock::new(hosted),
        })
    }

    fn get(&self, id: &LearnerId) -> Result<Arc<RwLock<Hosted>>, LabError> {
        read(&self.hosted)
            .get(id)
            .cloned()
            .ok_or_else(|| LabError::NotFound(id.to_string()))
    }

    /// Number of hosted learners.
    pub fn len(&self) -> usize {
        read(&self.hosted).len()
    }

    /// True when no learner is hosted.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Validates, builds and stores a new learner.
    pub fn create(&self, spec: CreateLearner) -> Result<(LearnerId, LearnerView), LabError> {
        let bounds = Bounds::new(spec.bounds)?;
        let mut params = LearnerParams::for_bounds(&bounds);
        if let Some(v) = spec.signal_std {
            params.signal_std = v;
        }
        if let Some(v) = spec.noise_std {
            params.noise_std = v;
        }
        if let Some(v) = spec.kernel_widths {
            params.kernel_widths = v;
        }
        let mut learner = Learner::with_observations(bounds.clone(), params, spec.initial.clone())?;
        if spec.fit_widths && !spec.initial.is_empty() {
            learner.fit_widths(&WidthFit::default());
        }
        let id = LearnerId::random();
        let created_at = now_rfc3339();
        let record = LearnerRecord {
            id: id.to_string(),
            created_at: created_at.clone(),
            bounds,
            params: learner.params().clone(),
            fit_widths: spec.fit_widths,
        };
        let prior: Vec<(Vec<f64>, f64)> = spec
            .initial
            .iter()
            .map(|o| (o.x.clone(), o.reward))
            .collect();
        self.store.insert_learner(&record, &prior)?;
        let observations = prior
            .into_iter()
            .enumerate()
            .map(|(seq, (x, reward))| ObservationRecord {
                seq: seq as i64,
                x,
                reward,
                source: ObservationSource::Prior,
                created_at: created_at.clone(),
            })
            .collect();
        let hosted = Hosted {
            record,
            learner,
            observations,
        };
        let view = hosted.view();
        write(&self.hosted).insert(id.clone(), Arc::new(RwLock::new(hosted)));
        Ok((id, view))
    }

    /// The next action to try.
    pub fn ask(&self, id: &LearnerId) -> Result<Suggestion, LabError> {
        let h = self.get(id)?;
        let suggestion = read(&h).learner.ask();
        Ok(suggestion)
    }

    /// Records a trial's reward: validated, committed to the store, then learned.
    pub fn tell(&self, id: &LearnerId, x: &[f64], reward: f64) -> Result<LearnerView, LabError> {
        self.tell_from(id, x, reward, ObservationSource::Trial)
    }

    /// Like [`tell`](Self::tell), recording where the observation came from (`Prior` for
    /// demonstrated grasps added later).
    pub fn tell_from(
        &self,
        id: &LearnerId,
        x: &[f64],
        reward: f64,
        source: ObservationSource,
    ) -> Result<LearnerView, LabError> {
        let h = self.get(id)?;
        let mut hosted = write(&h);
        // Validate on a throw-away check first so that a refused tell writes nothing.
        Learner::check_observation(hosted.learner.bounds(), x, reward)?;
        // A refitted model is built before the commit and stored with the observation, so that
        // what is stored is what answers, and a failed commit changes nothing.
        let refitted =
            (hosted.record.fit_widths && refits_at(hosted.observations.len() + 1)).then(|| {
                let mut next = hosted.learner.clone();
                next.tell(x, reward)
                    .expect("the observation was validated above");
                next.fit_widths(&WidthFit::default());
                next
            });
        let seq = self.store.append_observation_with_params(
            id.as_str(),
            x,
            reward,
            source,
            refitted.as_ref().map(Learner::params),
        )?;
        match refitted {
            Some(next) => {
                hosted.record.params = next.params().clone();
                hosted.learner = next;
            }
            None => hosted
                .learner
                .tell(x, reward)
                .expect("the observation was validated above"),
        }
        hosted.observations.push(ObservationRecord {
            seq,
            x: x.to_vec(),
            reward,
            source,
            created_at: now_rfc3339(),
        });
        Ok(hosted.view())
    }

    /// The posterior mean μ(x) and latent standard deviation σ(x) of a learner at `x`.
    pub fn predict(&self, id: &LearnerId, x: &[f64]) -> Result<(f64, f64), LabError> {
        let h = self.get(id)?;
        let hosted = read(&h);
        Learner::check_observation(hosted.learner.bounds(), x, 0.0)?;
        Ok(hosted.learner.predict(x))
    }

    /// One learner's settings and observations.
    pub fn view(&self, id: &LearnerId) -> Result<LearnerView, LabError> {
        let h = self.get(id)?;
        let view = read(&h).view();
        Ok(view)
    }

    /// Every learner, oldest first.
    pub fn list(&self) -> Vec<LearnerView> {
        let all: Vec<_> = read(&self.hosted).values().cloned().collect();
        let mut views: Vec<LearnerView> = all.iter().map(|h| read(h).view()).collect();
        views.sort_by(|a, b| a.record.created_at.cmp(&b.record.created_at));
        views
    }

    /// Deletes a learner and its observations.
    pub fn delete(&self, id: &LearnerId) -> Result<(), LabError> {
        let mut hosted = write(&self.hosted);
        if !hosted.contains_key(id) {
            return Err(LabError::NotFound(id.to_string()));
        }
        self.store.delete_learner(id.as_str())?;
        hosted.remove(id);
        Ok(())
    }

    /// μ, σ and M on a slice through `at` (default: the best observation, or the centre).
    pub fn landscape(
        &self,
        id: &LearnerId,
        dims: &[usize],
        resolution: usize,
        at: Option<Vec<f64>>,
    ) -> Result<Landscape, LabError> {
        let h = self.get(id)?;
        let hosted = read(&h);
        let l = &hosted.learner;
        let at = at.unwrap_or_else(|| match l.best() {
            Some((_, o, _)) => o.x.clone(),
            None => l.bounds().centre(),
        });
        Ok(landscape(l, dims, resolution, &at)?)
    }
}

fn read<T>(l: &RwLock<T>) -> std::sync::RwLockReadGuard<'_, T> {
    l.read().unwrap_or_else(|e| e.into_inner())
}

fn write<T>(l: &RwLock<T>) -> std::sync::RwLockWriteGuard<'_, T> {
    l.write().unwrap_or_else(|e| e.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> CreateLearner {
        CreateLearner {
            bounds: vec![[0.0, 1.0]],
            initial: vec![Observation {
                x: vec![0.2],
                reward: 0.4,
            }],
            ..CreateLearner::default()
        }
    }

    #[test]
    fn tells_survive_a_reload_and_refused_tells_leave_no_trace() {
        let dir = tempfile::tempdir().unwrap();
        let id = {
            let lab = Learners::load(Arc::new(Store::open(dir.path()).unwrap())).unwrap();
            let (id, _) = lab.create(spec()).unwrap();
            lab.tell(&id, &[0.5], 0.9).unwrap();
            assert!(matches!(
                lab.tell(&id, &[0.5], 2.0),
                Err(LabError::Invalid(_))
            ));
            assert!(matches!(
                lab.tell(&id, &[0.5, 0.1], 0.5),
                Err(LabError::Invalid(_))
            ));
            id
        };
        let lab = Learners::load(Arc::new(Store::open(dir.path()).unwrap())).unwrap();
        let v = lab.view(&id).unwrap();
        assert_eq!(v.observations.len(), 2);
        assert_eq!(v.observations[1].x, vec![0.5]);
        assert_eq!(v.best.unwrap().0, 1);
        lab.delete(&id).unwrap();
        assert!(matches!(lab.view(&id), Err(LabError::NotFound(_))));
    }

    #[test]
    fn fitted_widths_are_refitted_as_data_arrives_and_a_reload_rebuilds_the_refitted_model() {
        // A reward that varies on a scale of 0.05 in a range of 1, of which the initial data
        // (two distant points) say nothing.
        let reward = |x: f64| 0.5 + 0.4 * (x / 0.05).sin();
        let dir = tempfile::tempdir().unwrap();
        let (id, initial, refitted, answer) = {
            let lab = Learners::load(Arc::new(Store::open(dir.path()).unwrap())).unwrap();
            let (id, view) = lab
                .create(CreateLearner {
                    bounds: vec![[0.0, 1.0]],
                    initial: [0.1, 0.9]
                        .iter()
                        .map(|&x| Observation {
                            x: vec![x],
                            reward: reward(x),
                        })
                        .collect(),
                    fit_widths: true,
                    ..CreateLearner::default()
                })
                .unwrap();
            for i in 0..40 {
                let x = i as f64 / 39.0;
                lab.tell(&id, &[x], reward(x)).unwrap();
            }
            let refitted = lab.view(&id).unwrap().record.params.kernel_widths[0];
            let answer = lab.ask(&id).unwrap().x;
            (id, view.record.params.kernel_widths[0], refitted, answer)
        };
        assert!(
            refitted < initial / 3.0,
            "initial {initial}, after 40 tells {refitted}"
        );
        let lab = Learners::load(Arc::new(Store::open(dir.path()).unwrap())).unwrap();
        assert_eq!(
            lab.view(&id).unwrap().record.params.kernel_widths[0],
            refitted
        );
        assert_eq!(lab.ask(&id).unwrap().x, answer);
    }

    #[test]
    fn widths_given_by_the_client_are_never_refitted() {
        let lab = Learners::load(Arc::new(Store::in_memory().unwrap())).unwrap();
        let (id, _) = lab.create(spec()).unwrap();
        for i in 0..10 {
            lab.tell(&id, &[i as f64 / 10.0], 0.5).unwrap();
        }
        assert_eq!(
            lab.view(&id).unwrap().record.params.kernel_widths,
            vec![0.15]
        );
    }

    #[test]
    fn refits_follow_the_schedule() {
        let at: Vec<usize> = (1..=1100).filter(|&n| refits_at(n)).collect();
        assert_eq!(at.len(), 127 + 1);
        assert_eq!(&at[..2], &[2, 3]);
        assert_eq!(&at[at.len() - 2..], &[REFIT_EVERY_TELL_UP_TO, LAST_REFIT]);
    }

    #[test]
    fn invalid_creations_store_nothing() {
        let lab = Learners::load(Arc::new(Store::in_memory().unwrap())).unwrap();
        let bad = CreateLearner {
            bounds: vec![[1.0, 0.0]],
            ..spec()
        };
        assert!(lab.create(bad).is_err());
        let bad = CreateLearner {
            kernel_widths: Some(vec![0.1, 0.1]),
            ..spec()
        };
        assert!(lab.create(bad).is_err());
        assert!(lab.is_empty());
    }
}
