//! Numerical kernels that the math modules share (the learner's kernel values, the planner's
//! detractor weights); like them, it depends on nothing of ours.

mod exp;
pub mod simd;

pub use exp::{Exponential, Fused, Plain, exp_nonpositive, exp_nonpositive_fused, kernel_values};
