//! A validated scene: table, objects, cameras, grasp space, file references and ECVD settings.

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::camera::Camera;
use super::ecvd_settings::EcvdSettings;
use super::file::SceneFile;
use super::file_ref::FileRef;
use super::grasp_space::GraspSpace;
use super::instance::SceneInstance;
use super::object::Object;
use super::table::Table;
use super::validate::validate;
use super::warning::{FieldIssue, SceneError};

/// A scene whose every field has been checked; built only by [`Scene::from_toml`].
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub(super) file: SceneFile,
    pub(super) table: Table,
    pub(super) objects: Vec<Object>,
    pub(super) target: usize,
    pub(super) cameras: Vec<Camera>,
    pub(super) grasp_space: GraspSpace,
    pub(super) grasp_demonstrations: FileRef,
    pub(super) motion_demonstration: FileRef,
    pub(super) robot_urdf: FileRef,
    pub(super) roots: Vec<PathBuf>,
}

/// A scene together with the warnings its validation produced (e.g. a referenced file missing).
#[derive(Debug, Clone, PartialEq)]
pub struct ValidatedScene {
    /// The scene.
    pub scene: Scene,
    /// Problems that do not prevent using the scene.
    pub warnings: Vec<FieldIssue>,
}

impl Scene {
    /// Parses and validates TOML text. Relative file references resolve against `roots` in
    /// order (for a shipped scene: the `scenes/` directory, then the repository root).
    pub fn from_toml(text: &str, roots: &[PathBuf]) -> Result<ValidatedScene, SceneError> {
        let deserializer = toml::Deserializer::parse(text).map_err(|e| SceneError::Parse {
            field: ".".into(),
            message: toml_message(&e, text),
        })?;
        let file: SceneFile =
            serde_path_to_error::deserialize(deserializer).map_err(|e| SceneError::Parse {
                field: e.path().to_string(),
                message: toml_message(e.inner(), text),
            })?;
        validate(file, roots)
    }

    /// Reads and validates a scene file; references resolve against its directory, then that
    /// directory's parent.
    pub fn from_path(path: &Path) -> Result<ValidatedScene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|e| SceneError::Parse {
            field: ".".into(),
            message: format!("cannot read {}: {e}", path.display()),
        })?;
        let dir = path.parent().unwrap_or(Path::new(".")).to_owned();
        let mut roots = vec![dir.clone()];
        roots.extend(dir.parent().map(Path::to_owned));
        Self::from_toml(&text, &roots)
    }

    /// The document as written (after defaults were filled in).
    pub fn file(&self) -> &SceneFile {
        &self.file
    }
    /// The TOML text of the document with all defaults spelled out.
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.file).expect("a validated scene serialises")
    }
    /// The table.
    pub fn table(&self) -> &Table {
        &self.table
    }
    /// All objects; the target is `objects()[target_index()]`.
    pub fn objects(&self) -> &[Object] {
        &self.objects
    }
    /// Index of the target in `objects()`.
    pub fn target_index(&self) -> usize {
        self.target
    }
    /// The object to grasp.
    pub fn target(&self) -> &Object {
        &self.objects[self.target]
    }
    /// The clutter: every object but the target.
    pub fn clutter(&self) -> impl Iterator<Item = &Object> {
        self.objects
            .iter()
            .enumerate()
            .filter(move |(i, _)| *i != self.target)
            .map(|(_, o)| o)
    }
    /// All cameras (at least one).
    pub fn cameras(&self) -> &[Camera] {
        &self.cameras
    }
    /// The camera called `name`.
    pub fn camera(&self, name: &str) -> Option<&Camera> {
        self.cameras.iter().find(|c| c.name() == name)
    }
    /// Grasp parameter bounds and their meaning.
    pub fn grasp_space(&self) -> &GraspSpace {
        &self.grasp_space
    }
    /// Reference to the demonstrated-grasps CSV.
    pub fn grasp_demonstrations(&self) -> &FileRef {
        &self.grasp_demonstrations
    }
    /// Reference to the demonstrated motion.
    pub fn motion_demonstration(&self) -> &FileRef {
        &self.motion_demonstration
    }
    /// Reference to the robot's URDF.
    pub fn robot_urdf(&self) -> &FileRef {
        &self.robot_urdf
    }
    /// Pose of the robot's base (its URDF root link) in the world: `robot.base_position`, axes
    /// parallel to the world's.
    pub fn world_from_robot_base(&self) -> nalgebra::Isometry3<f64> {
        nalgebra::Isometry3::translation(
            self.file.robot.base_position[0],
            self.file.robot.base_position[1],
            self.file.robot.base_position[2],
        )
    }
    /// Where a reference resolves, if the file exists.
    pub fn resolve(&self, reference: &FileRef) -> Option<PathBuf> {
        reference.resolve(&self.roots)
    }
    /// ECVD extraction settings.
    pub fn ecvd(&self) -> &EcvdSettings {
        &self.file.ecvd
    }
    /// Every object at its nominal placement.
    pub fn nominal_instance(&self) -> SceneInstance {
        SceneInstance {
            world_from_objects: self
                .objects
                .iter()
                .map(|o| o.placement().nominal())
                .collect(),
            target: self.target,
        }
    }
    /// Every object at a placement drawn from its randomisation; the same seed gives the same
    /// instance.
    pub fn instance(&self, seed: u64) -> SceneInstance {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        SceneInstance {
            world_from_objects: self
                .objects
                .iter()
                .map(|o| o.placement().sample(&mut rng))
                .collect(),
            target: self.target,
        }
    }
}

/// The parser's message with the line and column it points at.
fn toml_message(e: &toml::de::Error, text: &str) -> String {
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            format!("line {line}, column {column}: {}", e.message().trim())
        }
        None => e.message().trim().to_owned(),
    }
}
