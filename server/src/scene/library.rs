//! The scene library: shipped scenes in `scenes/` and uploaded ones under the data directory.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::name::SceneName;
use super::validated_scene::{Scene, ValidatedScene};
use super::warning::SceneError;

/// Where a scene comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SceneSource {
    /// Shipped with the repository in `scenes/`.
    Builtin,
    /// Uploaded and stored under the data directory.
    Uploaded,
}

/// One entry of the scene list.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneSummary {
    /// The scene's name (its file name without `.toml`).
    pub name: String,
    /// The scene's description, empty when it does not validate.
    pub description: String,
    /// Where it comes from.
    pub source: SceneSource,
    /// Why it does not validate, if it does not.
    pub error: Option<String>,
}

/// Why a library operation failed.
#[derive(Debug, thiserror::Error)]
pub enum LibraryError {
    /// No scene of that name exists.
    #[error("no scene named {name:?}")]
    NotFound {
        /// The requested name.
        name: String,
    },
    /// A scene of that name exists already (uploads never overwrite).
    #[error("a scene named {name:?} exists already")]
    AlreadyExists {
        /// The requested name.
        name: String,
    },
    /// The library has no data directory, so nothing can be uploaded.
    #[error("the scene library has no data directory")]
    NoDataDir,
    /// The scene does not validate.
    #[error(transparent)]
    Invalid(#[from] SceneError),
    /// The file system failed.
    #[error("{path}: {reason}")]
    Io {
        /// The file or directory involved.
        path: String,
        /// What the OS reported.
        reason: String,
    },
}

fn io_error(path: &Path, e: std::io::Error) -> LibraryError {
    LibraryError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

/// Shipped scenes (read-only) and uploaded scenes in `DATA_DIR/scenes/`.
#[derive(Debug, Clone)]
pub struct SceneLibrary {
    builtin_dir: PathBuf,
    data_dir: Option<PathBuf>,
    uploaded_dir: Option<PathBuf>,
    /// Where `bench landscape` reports of the shipped scenes are looked up (`<dir>/<scene>/`).
    oracle_dir: Option<PathBuf>,
}

impl SceneLibrary {
    /// A library over `builtin_dir` (the repository's `scenes/`) and, if given, the data directory,
    /// whose `scenes/` subdirectory holds uploads.
    pub fn new(builtin_dir: impl Into<PathBuf>, data_dir: Option<&Path>) -> Self {
        Self {
            builtin_dir: builtin_dir.into(),
            data_dir: data_dir.map(Path::to_owned),
            uploaded_dir: data_dir.map(|d| d.join("scenes")),
            oracle_dir: None,
        }
    }

    /// The same library, looking the shipped scenes' oracles up in `dir` (a directory of
    /// `bench landscape` reports, one subdirectory per scene, as `server/docs/landscapes/`).
    pub fn with_oracle_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.oracle_dir = Some(dir.into());
        self
    }

    /// The measured oracle of scene `name` ([`super::read_oracle`]), when it is a shipped
    /// scene and a landscape report of it (or of its plain object) exists. An uploaded scene has
    /// none: its name says nothing about what was measured. A report that cannot be read is
    /// logged and taken as none.
    pub fn oracle(&self, name: &SceneName) -> Option<super::Oracle> {
        let dir = self.oracle_dir.as_ref()?;
        let builtin = self
            .entries()
            .iter()
            .any(|(n, source, _)| n == name && *source == SceneSource::Builtin);
        if !builtin {
            return None;
        }
        super::read_oracle(dir, &super::oracle_candidates(name.as_str()))
            .map_err(|e| tracing::warn!("{e}"))
            .ok()
            .flatten()
    }

    /// The library of the repository this crate was built from (`scenes/` beside `server/`).
    pub fn shipped() -> Self {
        Self::new(Self::shipped_dir(), None)
    }

    /// The shipped scenes' directory: `scenes/` of the tree this crate was built in.
    pub fn shipped_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes")
    }

    /// `chosen`, else [`SceneLibrary::shipped_dir`] — the default of every command's
    /// `--scenes-dir`. Run from a checkout whose `scenes/` is another directory (a binary built
    /// in one tree measuring in another), the default would read the build tree's scenes and
    /// demonstrated grasps unawares, so it says which it reads.
    pub fn dir_or_shipped(chosen: Option<PathBuf>) -> PathBuf {
        chosen.unwrap_or_else(|| {
            let shipped = Self::shipped_dir();
            if let Some(here) = std::env::current_dir()
                .ok()
                .and_then(|cwd| other_scenes_dir(&cwd, &shipped))
            {
                tracing::warn!(
                    "reading the scenes of the tree this binary was built in, {}, not {}: pass \
                     --scenes-dir to run on those",
                    shipped.display(),
                    here.display()
                );
            }
            shipped
        })
    }

    /// The repository's directory of the shipped scenes' landscape reports
    /// (`server/docs/landscapes/`), where their oracles are read.
    pub fn shipped_oracle_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/landscapes")
    }

    /// Directories references resolve against, in order: the scene's own directory, the
    /// shipped scenes, the repository root.
    fn roots(&self, own_dir: &Path) -> Vec<PathBuf> {
        let mut roots = vec![own_dir.to_owned()];
        if own_dir != self.builtin_dir {
            roots.push(self.builtin_dir.clone());
        }
        roots.extend(self.builtin_dir.parent().map(Path::to_owned));
        roots
    }

    fn names_in(dir: &Path) -> Vec<SceneName> {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return Vec::new();
        };
        let mut names: Vec<SceneName> = entries
            .filter_map(Result::ok)
            .filter_map(|e| {
                let file_name = e.file_name().into_string().ok()?;
                SceneName::new(file_name.strip_suffix(".toml")?).ok()
            })
            .collect();
        names.sort();
        names
    }

    /// Every scene name with its source; builtin names shadow uploaded ones.
    fn entries(&self) -> Vec<(SceneName, SceneSource, PathBuf)> {
        let mut entries: Vec<_> = Self::names_in(&self.builtin_dir)
            .into_iter()
            .map(|n| {
                let path = self.builtin_dir.join(n.file_name());
                (n, SceneSource::Builtin, path)
            })
            .collect();
        if let Some(dir) = &self.uploaded_dir {
            for n in Self::names_in(dir) {
                if !entries.iter().any(|(m, _, _)| *m == n) {
                    let path = dir.join(n.file_name());
                    entries.push((n, SceneSource::Uploaded, path));
                }
            }
        }
        entries
    }

    /// Lists all scenes, shipped first, each with its description or validation error.
    pub fn list(&self) -> Vec<SceneSummary> {
        self.entries()
            .into_iter()
            .map(|(name, source, path)| {
                let loaded = self.load_path(&path);
                SceneSummary {
                    name: name.to_string(),
                    description: loaded
                        .as_ref()
                        .map(|v| v.scene.file().description.clone())
                        .unwrap_or_default(),
                    source,
                    error: loaded.err().map(|e| e.to_string()),
                }
            })
            .collect()
    }

    fn load_path(&self, path: &Path) -> Result<ValidatedScene, LibraryError> {
        let text = std::fs::read_to_string(path).map_err(|e| io_error(path, e))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Ok(Scene::from_toml(&text, &self.roots(dir))?)
    }

    /// Loads and validates the scene called `name`.
    pub fn load(&self, name: &SceneName) -> Result<ValidatedScene, LibraryError> {
        let (_, _, path) = self
            .entries()
            .into_iter()
            .find(|(n, _, _)| n == name)
            .ok_or_else(|| LibraryError::NotFound {
                name: name.to_string(),
            })?;
        self.load_path(&path)
    }

    /// Validates `text` as it would be stored, without storing it.
    pub fn validate(&self, text: &str) -> Result<ValidatedScene, SceneError> {
        let own = self
            .uploaded_dir
            .clone()
            .unwrap_or_else(|| self.builtin_dir.clone());
        Scene::from_toml(text, &self.roots(&own))
    }

    /// Validates and stores an uploaded scene as `DATA_DIR/scenes/NAME.toml`. Nothing is written
    /// when the scene is invalid or the name is taken.
    pub fn store(&self, name: &SceneName, text: &str) -> Result<ValidatedScene, LibraryError> {
        let dir = self.uploaded_dir.as_ref().ok_or(LibraryError::NoDataDir)?;
        if self.entries().iter().any(|(n, _, _)| n == name) {
            return Err(LibraryError::AlreadyExists {
                name: name.to_string(),
            });
        }
        let validated = self.validate(text)?;
        std::fs::create_dir_all(dir).map_err(|e| io_error(dir, e))?;
        let path = dir.join(name.file_name());
        // Write to a temporary file and rename, so a crash never leaves half a scene behind.
        let tmp = dir.join(format!(".{}.tmp", name.file_name()));
        std::fs::write(&tmp, text).map_err(|e| io_error(&tmp, e))?;
        std::fs::rename(&tmp, &path).map_err(|e| io_error(&path, e))?;
        Ok(validated)
    }
}

impl SceneLibrary {
    /// Stores an uploaded observation file (already checked by the caller, e.g. a PLY cloud)
    /// of scene `name` as `DATA_DIR/observations/NAME/ID.EXTENSION` and returns the new id.
    /// `extension` must be a short lowercase word such as `ply`.
    pub fn store_observation(
        &self,
        name: &SceneName,
        extension: &str,
        bytes: &[u8],
    ) -> Result<String, LibraryError> {
        let data = self.data_dir.as_ref().ok_or(LibraryError::NoDataDir)?;
        assert!(
            !extension.is_empty() && extension.chars().all(|c| c.is_ascii_lowercase()),
            "extension {extension:?} is chosen by the caller, never by a client"
        );
        if !self.entries().iter().any(|(n, _, _)| n == name) {
            return Err(LibraryError::NotFound {
                name: name.to_string(),
            });
        }
        let dir = data.join("observations").join(name.as_str());
        std::fs::create_dir_all(&dir).map_err(|e| io_error(&dir, e))?;
        let id = uuid::Uuid::new_v4().to_string();
        let tmp = dir.join(format!(".{id}.tmp"));
        let path = dir.join(format!("{id}.{extension}"));
        std::fs::write(&tmp, bytes).map_err(|e| io_error(&tmp, e))?;
        std::fs::rename(&tmp, &path).map_err(|e| io_error(&path, e))?;
        Ok(id)
    }
}

/// `cwd`'s `scenes/` when it is another directory than `shipped`.
fn other_scenes_dir(cwd: &Path, shipped: &Path) -> Option<PathBuf> {
    let here = cwd.join("scenes").canonicalize().ok()?;
    match shipped.canonicalize() {
        Ok(shipped) if shipped == here => None,
        _ => Some(here),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scenes_directory_beside_the_caller_that_is_not_the_built_ones_is_named() {
        let shipped = SceneLibrary::shipped_dir();
        let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        // Run from the repository the binary was built in: nothing to say.
        assert_eq!(other_scenes_dir(&repo, &shipped), None);
        // Run where there is no scenes/: nothing to say.
        let other = std::env::temp_dir().join(format!("grasplab-other-{}", std::process::id()));
        std::fs::create_dir_all(&other).unwrap();
        let without = other_scenes_dir(&other, &shipped);
        // Run from another checkout: its scenes/ is named.
        std::fs::create_dir_all(other.join("scenes")).unwrap();
        let expected = other.join("scenes").canonicalize().unwrap();
        let named = other_scenes_dir(&other, &shipped);
        std::fs::remove_dir_all(&other).unwrap();
        assert_eq!(without, None);
        assert_eq!(named, Some(expected));
    }

    const SHIPPED: [&str; 6] = [
        "paddle",
        "paddle-clutter",
        "watering-can",
        "watering-can-clutter",
        "wooden-box",
        "wooden-box-clutter",
    ];

    fn paddle_text() -> String {
        std::fs::read_to_string(SceneLibrary::shipped().builtin_dir.join("paddle.toml")).unwrap()
    }

    fn issues_of(text: &str) -> Vec<String> {
        match SceneLibrary::shipped().validate(text) {
            Ok(_) => vec![],
            Err(SceneError::Parse { field, message }) => vec![format!("{field}: {message}")],
            Err(SceneError::Invalid { issues }) => issues.iter().map(ToString::to_string).collect(),
        }
    }

    #[test]
    fn every_shipped_scene_parses_and_validates() {
        let library = SceneLibrary::shipped();
        let list = library.list();
        for name in SHIPPED {
            let entry = list
                .iter()
                .find(|s| s.name == name)
                .unwrap_or_else(|| panic!("{name} not listed"));
            assert_eq!(entry.error, None, "{name}");
            let v = library.load(&SceneName::new(name).unwrap()).unwrap();
            // The demonstrated grasps resolve and parse, with the paper's counts (Section 2.6).
            let path = v
                .scene
                .resolve(v.scene.grasp_demonstrations())
                .expect("grasps file ships");
            let grasps =
                super::super::parse_demonstrated_grasps(&std::fs::read_to_string(path).unwrap())
                    .unwrap();
            let expected = match v.scene.target().name() {
                "paddle" => 25,
                "watering-can" => 10,
                _ => 7,
            };
            assert_eq!(grasps.len(), expected, "{name}");
            assert!(
                grasps
                    .iter()
                    .all(|g| v.scene.grasp_space().contains(&g.params)),
                "{name}"
            );
            // Only the files other engineers ship may be missing.
            for w in &v.warnings {
                assert!(
                    w.field == "motion.demonstration" || w.field == "robot.urdf",
                    "{name}: {w}"
                );
            }
            if name.ends_with("-clutter") {
                assert!(v.scene.clutter().count() >= 5, "{name}");
            }
            // A written-out scene reads back the same.
            let again = Scene::from_toml(
                &v.scene.to_toml(),
                std::slice::from_ref(&library.builtin_dir),
            )
            .unwrap();
            assert_eq!(again.scene.file(), v.scene.file());
        }
    }

    #[test]
    fn broken_scenes_get_errors_naming_the_field() {
        let text = paddle_text();
        let cases = [
            (
                text.replace("mass = 0.09", "mass = -1.0"),
                "objects[0].mass: must be > 0",
            ),
            (
                text.replace("radius = 0.075", "radius = 0.0"),
                "objects[0].parts[0].radius: must be > 0",
            ),
            (
                text.replace("target = \"paddle\"", "target = \"bat\""),
                "target: \"bat\" names no object",
            ),
            (
                text.replace("name = \"front\"", "name = \"Front Cam\""),
                "cameras[0].name: camera name contains",
            ),
            (
                text.replace("fov = 0.9\n", "fov = 4.0\n"),
                "cameras[0].fov: must lie in (0, π)",
            ),
            (
                text.replace("hi = [-0.04,", "hi = [-0.3,"),
                "grasp.hi[0]: must exceed grasp.lo[0]",
            ),
            (
                text.replace("\"grasps/paddle.csv\"", "\"../grasps/paddle.csv\""),
                "grasp.demonstrations: \"../grasps/paddle.csv\" must be a relative path without '..'",
            ),
            (
                text.replace("\"robots/pa10-barrett.urdf\"", "\"/robots/pa10.urdf\""),
                "robot.urdf:",
            ),
            (
                text.replace("dropout = 0.1", "dropout = 1.5"),
                "ecvd.dropout: must lie in [0, 1)",
            ),
            (
                text.replace("spacing = 0.005", "spacing = 0.0"),
                "ecvd.spacing: must be >= 0.0005",
            ),
            (
                text.replace("mass = 0.09", "mass = \"heavy\""),
                "objects[0].mass: ",
            ),
            (text.replace("mass = 0.09\n", ""), "objects[0]: "),
            (
                text.replace("friction = 0.8", "friction = 0.8\ncolour = \"red\""),
                "objects[0].colour: ",
            ),
            (
                text.replace("shape = \"box\"", "shape = \"cone\""),
                "objects[0].parts[1].shape: line ",
            ),
            (text.replace("[table]", "[table"), ".: line "),
        ];
        for (broken, expected) in cases {
            let issues = issues_of(&broken);
            assert!(
                issues.iter().any(|i| i.starts_with(expected)),
                "expected {expected:?}, got {issues:?}"
            );
        }
        // Several problems are reported together.
        let two = text
            .replace("mass = 0.09", "mass = 0.0")
            .replace("dropout = 0.1", "dropout = -1.0");
        assert_eq!(issues_of(&two).len(), 2);
    }

    #[test]
    fn only_shipped_scenes_have_an_oracle_and_a_clutter_scene_takes_its_objects() {
        let data = tempfile::tempdir().unwrap();
        let oracles = tempfile::tempdir().unwrap();
        let report = "rank,mean,std\n1,0.6,0.05\n";
        for dir in ["paddle", "my-paddle"] {
            std::fs::create_dir(oracles.path().join(dir)).unwrap();
            std::fs::write(oracles.path().join(dir).join("reevaluated.csv"), report).unwrap();
        }
        let library = SceneLibrary::new(
            SceneLibrary::shipped().builtin_dir.clone(),
            Some(data.path()),
        )
        .with_oracle_dir(oracles.path());
        let uploaded = SceneName::new("my-paddle").unwrap();
        library.store(&uploaded, &paddle_text()).unwrap();
        let oracle = |name: &str| library.oracle(&SceneName::new(name).unwrap());
        assert_eq!(oracle("paddle").map(|o| o.mean), Some(0.6));
        assert_eq!(oracle("paddle-clutter").map(|o| o.mean), Some(0.6));
        assert_eq!(oracle("wooden-box"), None, "no report, no oracle");
        assert_eq!(
            oracle("my-paddle"),
            None,
            "a report under an uploaded name says nothing"
        );
        assert_eq!(SceneLibrary::shipped().oracle(&uploaded), None);
    }

    #[test]
    fn uploads_are_validated_stored_listed_and_never_overwrite() {
        let data = tempfile::tempdir().unwrap();
        let library = SceneLibrary::new(
            SceneLibrary::shipped().builtin_dir.clone(),
            Some(data.path()),
        );
        let name = SceneName::new("my-paddle").unwrap();
        let broken = paddle_text().replace("mass = 0.09", "mass = 0.0");
        assert!(matches!(
            library.store(&name, &broken),
            Err(LibraryError::Invalid(_))
        ));
        assert!(!data.path().join("scenes/my-paddle.toml").exists());
        library.store(&name, &paddle_text()).unwrap();
        assert!(library.list().iter().any(|s| s.name == "my-paddle"
            && s.source == SceneSource::Uploaded
            && s.error.is_none()));
        // Uploaded scenes resolve shipped files (the grasps CSV) too.
        let loaded = library.load(&name).unwrap();
        assert!(
            loaded
                .scene
                .resolve(loaded.scene.grasp_demonstrations())
                .is_some()
        );
        assert!(matches!(
            library.store(&name, &paddle_text()),
            Err(LibraryError::AlreadyExists { .. })
        ));
        let shipped = SceneName::new("paddle").unwrap();
        assert!(matches!(
            library.store(&shipped, &paddle_text()),
            Err(LibraryError::AlreadyExists { .. })
        ));
        assert!(matches!(
            library.load(&SceneName::new("nope").unwrap()),
            Err(LibraryError::NotFound { .. })
        ));
        assert!(matches!(
            SceneLibrary::shipped().store(&name, &paddle_text()),
            Err(LibraryError::NoDataDir)
        ));
        let id = library
            .store_observation(&shipped, "ply", b"ply\n")
            .unwrap();
        assert!(
            data.path()
                .join(format!("observations/paddle/{id}.ply"))
                .is_file()
        );
        assert!(matches!(
            library.store_observation(&SceneName::new("nope").unwrap(), "ply", b""),
            Err(LibraryError::NotFound { .. })
        ));
    }

    #[test]
    fn instances_are_seeded_and_stay_within_the_randomisation() {
        let v = SceneLibrary::shipped()
            .load(&SceneName::new("paddle-clutter").unwrap())
            .unwrap();
        let scene = v.scene;
        assert_eq!(scene.instance(3), scene.instance(3));
        assert_ne!(scene.instance(3), scene.instance(4));
        let nominal = scene.nominal_instance().world_from_target();
        for seed in 0..20 {
            let placed = scene.instance(seed).world_from_target();
            let offset = placed.translation.vector - nominal.translation.vector;
            assert!(
                offset.x.abs() <= 0.03 + 1e-12
                    && offset.y.abs() <= 0.03 + 1e-12
                    && offset.z.abs() < 1e-12
            );
            assert!(placed.rotation.angle_to(&nominal.rotation) <= 0.25 + 1e-9);
        }
        // Clutter does not move: its randomisation is zero.
        assert_eq!(
            scene.instance(5).world_from_objects()[1],
            scene.nominal_instance().world_from_objects()[1]
        );
        let geometry = super::super::SceneGeometry::new(&scene, &scene.instance(1));
        let json = serde_json::to_value(&geometry).unwrap();
        assert_eq!(
            json["objects"].as_array().unwrap().len(),
            scene.objects().len()
        );
        assert_eq!(json["objects"][0]["parts"][0]["shape"]["kind"], "cylinder");
    }
}
