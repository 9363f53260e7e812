//! The scene representation the reactive controller works on: observed descriptors plus the
//! object model projected with the estimated pose (Section 3 and 4.2.1 of the paper).

use nalgebra::Isometry3;

use super::cloud::EcvdCloud;
use super::ecvd::Ecvd;
use super::neighbour_grid::NeighbourGrid;

/// How observed descriptors are told apart into the target's, the table's and the clutter's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClutterParams {
    /// An observed descriptor within this distance of a projected model descriptor is the
    /// target's, m (default `0.02`: twice the pose estimate's typical error, so that the
    /// target's own observed edges never count as clutter).
    pub object_margin: f64,
    /// A descriptor at most this high above the table top (z = 0) lies on the table, m (default
    /// `0.01`): the table's edges and the footprints of objects standing on it.
    pub table_margin: f64,
}

impl Default for ClutterParams {
    fn default() -> Self {
        Self {
            object_margin: 0.02,
            table_margin: 0.01,
        }
    }
}

/// Observed scene descriptors and the projected object model, both in the world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneRepresentation {
    scene_in_world: EcvdCloud,
    object_in_world: EcvdCloud,
    world_from_object: Isometry3<f64>,
}

impl SceneRepresentation {
    /// Projects `model_in_object` with `world_from_object` beside the observed descriptors.
    pub fn new(
        scene_in_world: EcvdCloud,
        model_in_object: &EcvdCloud,
        world_from_object: Isometry3<f64>,
    ) -> Self {
        Self {
            scene_in_world,
            object_in_world: model_in_object.transformed(&world_from_object),
            world_from_object,
        }
    }
    /// What the cameras saw: object and clutter alike, world frame.
    pub fn scene_in_world(&self) -> &EcvdCloud {
        &self.scene_in_world
    }
    /// The object model placed at the estimated pose, world frame; it includes the sides the
    /// cameras did not see.
    pub fn object_in_world(&self) -> &EcvdCloud {
        &self.object_in_world
    }
    /// The estimated pose the model was projected with.
    pub fn world_from_object(&self) -> Isometry3<f64> {
        self.world_from_object
    }
    /// Every descriptor, object model first, each flagged `true` when it belongs to the object
    /// model (the detractor field treats object and scene edges differently, Section 3.3).
    pub fn all(&self) -> impl Iterator<Item = (&Ecvd, bool)> {
        self.object_in_world
            .ecvds()
            .iter()
            .map(|e| (e, true))
            .chain(self.scene_in_world.ecvds().iter().map(|e| (e, false)))
    }

    /// Which descriptors of [`all`](Self::all), in its order, are clutter: observed, farther than
    /// `params.object_margin` from every model descriptor and above the table. Section 3.3 treats
    /// these "ECVDs pertaining to the scene rather than the object" differently: the hand keeps
    /// clear of them and the fingers close near them instead of opening.
    pub fn clutter_flags(&self, params: &ClutterParams) -> Vec<bool> {
        let model = self.object_in_world.ecvds();
        let grid = NeighbourGrid::new(model.iter().map(|e| e.position()), params.object_margin);
        let margin2 = params.object_margin * params.object_margin;
        let observed = self.scene_in_world.ecvds().iter().map(|e| {
            let p = e.position();
            if p.z <= params.table_margin {
                return false;
            }
            let mut near_object = false;
            grid.for_each_near(&p, params.object_margin, |i| {
                near_object |= (model[i].position() - p).norm_squared() <= margin2;
            });
            !near_object
        });
        std::iter::repeat_n(false, model.len())
            .chain(observed)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Vector3};

    fn edge(x: f64, y: f64, z: f64) -> Ecvd {
        Ecvd::new(Point3::new(x, y, z), Vector3::x()).unwrap()
    }

    #[test]
    fn observed_edges_away_from_the_object_and_above_the_table_are_clutter() {
        let model = EcvdCloud::new(vec![edge(0.0, 0.0, 0.05), edge(0.0, 0.02, 0.05)]);
        let world_from_object = Isometry3::translation(0.1, 0.0, 0.0);
        let seen = EcvdCloud::new(vec![
            edge(0.105, 0.0, 0.05), // the target's own edge, 5 mm off the projected model
            edge(0.1, 0.1, 0.12),   // a mug's rim 10 cm away
            edge(0.4, 0.3, 0.0),    // the table's edge
            edge(0.1, 0.1, 0.004),  // the mug's footprint on the table
        ]);
        let rep = SceneRepresentation::new(seen, &model, world_from_object);
        let flags = rep.clutter_flags(&ClutterParams::default());
        assert_eq!(flags, vec![false, false, false, true, false, false]);
        assert_eq!(flags.len(), rep.all().count());
    }
}
