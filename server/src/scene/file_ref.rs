//! A reference from a scene to another file: a relative path, never escaping its root.

use std::path::{Component, Path, PathBuf};

/// A checked relative path with `/` separators, no `..`, no absolute or drive prefix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileRef(String);

impl FileRef {
    /// Checks the syntax of a reference; the message names the problem.
    pub fn new(reference: &str) -> Result<Self, String> {
        if reference.is_empty() {
            return Err("must not be empty".into());
        }
        if reference.contains('\\') || reference.contains('\0') || reference.contains(':') {
            return Err(format!(
                "{reference:?} must be a relative path with '/' separators"
            ));
        }
        let path = Path::new(reference);
        for component in path.components() {
            match component {
                Component::Normal(_) => {}
                Component::CurDir => {}
                _ => {
                    return Err(format!(
                        "{reference:?} must be a relative path without '..'"
                    ));
                }
            }
        }
        Ok(Self(reference.to_owned()))
    }

    /// The reference as written.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The first existing file among `root/reference` for each root in order.
    pub fn resolve(&self, roots: &[PathBuf]) -> Option<PathBuf> {
        roots.iter().map(|r| r.join(&self.0)).find(|p| p.is_file())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_escapes_and_absolute_paths() {
        assert!(FileRef::new("demonstrations/reach-to-grasp.csv").is_ok());
        assert!(FileRef::new("./grasps/paddle.csv").is_ok());
        for bad in ["", "../x.csv", "a/../../x", "/etc/passwd", "C:\\x", "a\\b"] {
            assert!(FileRef::new(bad).is_err(), "{bad:?} accepted");
        }
    }
}
