//! Typed ids of hosted things: random on creation, checked when a client names one.

/// Whether `s` is a well-formed id: 1 to 64 characters from `[A-Za-z0-9_-]`.
pub fn is_valid_id(s: &str) -> bool {
    (1..=64).contains(&s.len())
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

/// Defines a typed id `$name` whose `parse` refuses a malformed id with `$not_found(id)`.
macro_rules! typed_id {
    ($(#[$meta:meta])* $name:ident, $error:ty, $not_found:path) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub struct $name(String);

        impl $name {
            /// A fresh random id.
            pub fn random() -> Self {
                Self(uuid::Uuid::new_v4().simple().to_string())
            }

            /// Checks an id given by a client; a malformed one cannot name anything.
            pub fn parse(s: &str) -> Result<Self, $error> {
                if $crate::lab::id::is_valid_id(s) {
                    Ok(Self(s.to_owned()))
                } else {
                    Err($not_found(s.chars().take(64).collect()))
                }
            }

            /// An id read back from the store.
            pub(crate) fn from_stored(s: String) -> Self {
                Self(s)
            }

            /// The id as text.
            pub fn as_str(&self) -> &str {
                &self.0
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(&self.0)
            }
        }
    };
}

pub(crate) use typed_id;
