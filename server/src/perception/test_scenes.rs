//! Small hand-made scenes for the perception tests.

use crate::scene::{Scene, SceneLibrary, SceneName};

/// A scene from object and camera TOML snippets, on a small table far below, with noise-free
/// settings unless `ecvd` says otherwise.
pub fn scene(objects: &str, cameras: &str, ecvd: &str) -> Scene {
    let text = format!(
        r#"
target = "target"
[table]
size = [0.1, 0.1, 0.01]
{objects}
{cameras}
[grasp]
lo = [-0.1, -0.1, -0.1, -0.5, -0.5, -0.5]
hi = [0.1, 0.1, 0.1, 0.5, 0.5, 0.5]
demonstrations = "grasps/paddle.csv"
[motion]
demonstration = "demonstrations/reach-to-grasp.csv"
[robot]
urdf = "robots/pa10-barrett.urdf"
[ecvd]
position_noise = 0.0
direction_noise = 0.0
dropout = 0.0
{ecvd}
"#
    );
    SceneLibrary::shipped()
        .validate(&text)
        .unwrap_or_else(|e| panic!("test scene invalid: {e}"))
        .scene
}

/// A shipped scene by name.
pub fn shipped(name: &str) -> Scene {
    SceneLibrary::shipped()
        .load(&SceneName::new(name).unwrap())
        .unwrap()
        .scene
}
