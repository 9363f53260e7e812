//! Perception: early-cognitive-vision edge descriptors (ECVDs) and what is computed from them.

mod ecvd;

pub use ecvd::{Ecvd, EcvdError};
