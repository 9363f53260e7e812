//! The Continuum Gaussian Bandits (CGB) learner: Gaussian-process reward model and mode search.
//!
//! Pure computation on nalgebra: no IO, no async, no logging. See Section 2 of the paper.

mod bounds;
mod cgb;
mod error;
pub mod gp;
pub mod hyperparameters;
mod landscape;
pub mod mode_search;
mod params;
mod square;
pub mod step_bound;

pub use bounds::Bounds;
pub use cgb::{Learner, Observation, Suggestion};
pub use error::LearnerError;
pub use hyperparameters::WidthFit;
pub use landscape::{Landscape, MAX_RESOLUTION, landscape};
pub use mode_search::{Maximum, SearchStats};
pub use params::{
    DEFAULT_NOISE_STD, DEFAULT_SIGNAL_STD, DEFAULT_WIDTH_FRACTION, LearnerParams, SearchParams,
};
