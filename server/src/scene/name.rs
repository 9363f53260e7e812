//! A validated scene name: `[a-z0-9-]{1,64}`, safe to turn into a file name.

use std::fmt;

/// Why a string is not a scene name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SceneNameError {
    /// The name is empty or longer than 64 characters.
    #[error("scene name has {length} characters; it must have 1 to 64")]
    BadLength {
        /// Number of characters in the rejected name.
        length: usize,
    },
    /// The name contains a character outside `[a-z0-9-]`.
    #[error(
        "scene name contains {character:?} at position {position}; only a-z, 0-9 and '-' are allowed"
    )]
    BadCharacter {
        /// The first offending character.
        character: char,
        /// Its position (0-based, in characters).
        position: usize,
    },
}

/// A scene name matching `[a-z0-9-]{1,64}`.
///
/// Because of this restricted alphabet a name can never contain a path separator, `..` as a
/// component, or anything a file system interprets: `dir.join(format!("{name}.toml"))` always
/// stays inside `dir`. Names are still never used as raw paths; the library builds the file name.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SceneName(String);

impl SceneName {
    /// Checks `name` and wraps it.
    pub fn new(name: &str) -> Result<Self, SceneNameError> {
        let length = name.chars().count();
        if !(1..=64).contains(&length) {
            return Err(SceneNameError::BadLength { length });
        }
        if let Some((position, character)) = name
            .chars()
            .enumerate()
            .find(|(_, c)| !(c.is_ascii_lowercase() || c.is_ascii_digit() || *c == '-'))
        {
            return Err(SceneNameError::BadCharacter {
                character,
                position,
            });
        }
        Ok(Self(name.to_owned()))
    }

    /// The name as a string slice.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The file name under which the scene is stored: `NAME.toml`.
    pub fn file_name(&self) -> String {
        format!("{}.toml", self.0)
    }
}

impl fmt::Display for SceneName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::str::FromStr for SceneName {
    type Err = SceneNameError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::new(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_the_alphabet_and_rejects_path_tricks() {
        assert!(SceneName::new("paddle-clutter").is_ok());
        assert!(SceneName::new("a").is_ok());
        assert!(SceneName::new(&"a".repeat(64)).is_ok());
        for bad in [
            "",
            "../etc",
            "Paddle",
            "a/b",
            "a.toml",
            "a b",
            "ä",
            &"a".repeat(65),
        ] {
            assert!(SceneName::new(bad).is_err(), "{bad:?} accepted");
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(5), ..Default::default() })]
        #[test]
        fn every_accepted_name_is_a_plain_file_name(s in "\\PC{0,70}") {
            if let Ok(name) = SceneName::new(&s) {
                let p = std::path::Path::new(&name.file_name()).to_owned();
                proptest::prop_assert_eq!(p.components().count(), 1);
                proptest::prop_assert!(!name.as_str().contains(".."));
            }
        }
    }
}
