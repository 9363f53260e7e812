//! ECVD extraction settings of a scene, every field with a documented default.

use serde::{Deserialize, Serialize};

/// How the simulated stereo edge system turns scene geometry into descriptors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EcvdSettings {
    /// Distance between neighbouring descriptors along an edge, metres (default `0.005`).
    pub spacing: f64,
    /// Mesh edges whose face normals differ by more than this are feature edges, radians
    /// (default `0.5236`, 30°). Box edges and cylinder rims have 90°.
    pub dihedral_threshold: f64,
    /// Standard deviation of the isotropic Gaussian noise on each position, metres
    /// (default `0.001`).
    pub position_noise: f64,
    /// Standard deviation of the direction perturbation angle, radians (default `0.035`, 2°).
    pub direction_noise: f64,
    /// Probability that a visible descriptor is not reported, in [0, 1) (default `0.1`).
    pub dropout: f64,
    /// An edge point counts as visible when the first surface a ray from the camera meets lies
    /// no more than this before it, metres (default `0.002`).
    pub occlusion_tolerance: f64,
    /// Number of viewpoints around the object from which the all-around model collects the
    /// contours of spheres, capsule ends and meshes (default `26`). Cylinder and capsule sides
    /// get generator lines all around at `spacing` instead.
    pub model_views: usize,
}

impl Default for EcvdSettings {
    fn default() -> Self {
        Self {
            spacing: 0.005,
            dihedral_threshold: 30f64.to_radians(),
            position_noise: 0.001,
            direction_noise: 2f64.to_radians(),
            dropout: 0.1,
            occlusion_tolerance: 0.002,
            model_views: 26,
        }
    }
}
