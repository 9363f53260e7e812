//! A scene observation: the descriptors of one or more cameras, accumulated in the world frame.

use super::cloud::EcvdCloud;
use super::extract::{LabelledEcvd, extract_labelled};
use crate::scene::{Scene, SceneInstance};

/// The accumulated views of a scene instance.
///
/// Views are accumulated by concatenation: an edge seen by two cameras appears twice, as two
/// noisy measurements, which pose estimation treats as independent evidence. Accumulating views
/// is how the paper proposes to model parts one camera cannot see (Section 4.2.2).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Observation {
    labelled: Vec<LabelledEcvd>,
}

impl Observation {
    /// An empty observation.
    pub fn new() -> Self {
        Self::default()
    }

    /// Every camera of the scene looking at `instance`, with noise seeded by `seed`.
    pub fn all_cameras(scene: &Scene, instance: &SceneInstance, seed: u64) -> Self {
        let mut observation = Self::new();
        for index in 0..scene.cameras().len() {
            observation.add_view(scene, instance, index, seed);
        }
        observation
    }

    /// Adds the view of camera `camera_index` (noise stream = camera index).
    pub fn add_view(
        &mut self,
        scene: &Scene,
        instance: &SceneInstance,
        camera_index: usize,
        seed: u64,
    ) {
        let camera = &scene.cameras()[camera_index];
        self.labelled.extend(extract_labelled(
            scene,
            instance,
            camera,
            seed,
            camera_index as u64,
        ));
    }

    /// The descriptors with their ground-truth labels.
    pub fn labelled(&self) -> &[LabelledEcvd] {
        &self.labelled
    }

    /// The descriptors, in the world frame.
    pub fn cloud_in_world(&self) -> EcvdCloud {
        EcvdCloud::new(self.labelled.iter().map(|l| l.ecvd).collect())
    }
}
