//! Demonstrated grasps — the scene's file and uploaded ones alike — turned into the learner's
//! prior data through one function.

use crate::learner::Observation;
use crate::scene::{DemonstratedGrasp, Scene, parse_demonstrated_grasps};

/// Why demonstrated grasps cannot become prior data.
#[derive(Debug, thiserror::Error)]
pub enum PriorError {
    /// The scene's demonstrated-grasps file is missing or malformed.
    #[error("demonstrated grasps of the scene: {0}")]
    SceneFile(String),
    /// A grasp lies outside the scene's grasp space, where the learner cannot hold it.
    #[error("demonstrated grasp {index} {params:?} lies outside the scene's grasp space")]
    OutsideGraspSpace {
        /// 0-based position in the list.
        index: usize,
        /// The grasp.
        params: [f64; 6],
    },
}

/// The learner's prior observations from demonstrated grasps: each grasp's six object-frame
/// parameters with its reward. Every grasp must lie in the scene's grasp space (the learner's
/// bounds); nothing is clamped, so a demonstration means exactly what it says.
pub fn prior_observations(
    scene: &Scene,
    grasps: &[DemonstratedGrasp],
) -> Result<Vec<Observation>, PriorError> {
    let space = scene.grasp_space();
    grasps
        .iter()
        .enumerate()
        .map(|(index, g)| {
            if space.contains(&g.params) {
                Ok(Observation {
                    x: g.params.to_vec(),
                    reward: g.reward,
                })
            } else {
                Err(PriorError::OutsideGraspSpace {
                    index,
                    params: g.params,
                })
            }
        })
        .collect()
}

/// The scene's demonstrated grasps (its `grasp.demonstrations` file).
pub fn scene_demonstrated_grasps(scene: &Scene) -> Result<Vec<DemonstratedGrasp>, PriorError> {
    let reference = scene.grasp_demonstrations();
    let path = scene
        .resolve(reference)
        .ok_or_else(|| PriorError::SceneFile(format!("{} not found", reference.as_str())))?;
    let text = std::fs::read_to_string(&path)
        .map_err(|e| PriorError::SceneFile(format!("{}: {e}", path.display())))?;
    parse_demonstrated_grasps(&text)
        .map_err(|e| PriorError::SceneFile(format!("{}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::SceneLibrary;

    #[test]
    fn the_scenes_grasps_become_observations_and_outside_ones_are_refused() {
        let library = SceneLibrary::shipped();
        let name = crate::scene::SceneName::new("wooden-box").unwrap();
        let scene = library.load(&name).unwrap().scene;
        let grasps = scene_demonstrated_grasps(&scene).unwrap();
        let prior = prior_observations(&scene, &grasps).unwrap();
        assert_eq!(prior.len(), grasps.len());
        assert_eq!(prior[0].x, grasps[0].params.to_vec());
        assert_eq!(prior[0].reward, grasps[0].reward);
        let mut outside = grasps[0];
        outside.params[0] = scene.grasp_space().hi()[0] + 1.0;
        assert!(matches!(
            prior_observations(&scene, &[grasps[0], outside]),
            Err(PriorError::OutsideGraspSpace { index: 1, .. })
        ));
    }
}
