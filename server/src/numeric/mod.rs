//! Numerical kernels that the math modules share (the learner's kernel values, the planner's
//! detractor weights); like them, it depends on nothing of ours.

mod exp;
pub mod simd;

pub use exp::{exp_nonpositive, kernel_values};
