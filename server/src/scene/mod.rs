//! Scenes: the TOML scene format, its validation, the shipped and uploaded scene library.

mod camera;
mod demonstrations;
mod display;
mod ecvd_settings;
mod file;
mod file_ref;
mod grasp_space;
mod instance;
mod library;
mod mesh;
mod name;
mod object;
mod oracle;
mod placement;
mod pose;
mod shape;
mod table;
mod validate;
mod validated_scene;
mod warning;

pub use camera::Camera;
pub use demonstrations::{DemonstratedGrasp, DemonstrationsError, parse_demonstrated_grasps};
pub use display::{CameraView, ObjectView, PartView, PoseView, SceneGeometry, ShapeView};
pub use ecvd_settings::EcvdSettings;
pub use file::{
    CameraFile, GraspFile, MotionFile, ObjectFile, PartFile, PlacementFile, RandomiseFile,
    RobotFile, SceneFile, TableFile,
};
pub use file_ref::FileRef;
pub use grasp_space::GraspSpace;
pub use instance::SceneInstance;
pub use library::{LibraryError, SceneLibrary, SceneSource, SceneSummary};
pub use mesh::{MeshError, TriMesh};
pub use name::{SceneName, SceneNameError};
pub use object::Object;
pub use oracle::{Oracle, OracleError, oracle_candidates, read_oracle};
pub use placement::Placement;
pub use pose::isometry_from_rpy;
pub use shape::{Part, Shape};
pub use table::Table;
pub use validated_scene::{Scene, ValidatedScene};
pub use warning::{FieldIssue, SceneError};
