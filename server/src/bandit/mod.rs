//! Continuum-armed bandit benchmark of Section 4.1: CGB against UCBC, CAB1, Zooming, GP-UCB
//! and random arms on random reward functions (Table 1 and Figure 8 of the paper).
//!
//! # The benchmark
//! - **1-D** (the paper's): 100 reward functions on [0, 1], each a clamped uniform degree-7
//!   B-spline through 8 control points drawn uniformly in [0, 1] (one degree-7 polynomial
//!   piece), rescaled to span exactly [0, 1] ([`spline`]). More control points make more local
//!   maxima: with 16, CGB's mean reward over the first 50 pulls fell to 0.87–0.88 on the tuning
//!   seed (kernel widths 0.09–0.13): the learner's locally greedy merit (σ_a = 0.75 caps the
//!   merit of unexplored arms) more often settles on a lower peak.
//! - **6-D** (our extension): reward functions on [0, 1]^6, each a sum of 6 isotropic Gaussian
//!   bumps with uniform centres, heights in [0.3, 1] and standard deviations in [0.25, 0.5],
//!   divided by its maximum ([`bumps`]).
//! - A pull of arm `x` returns `clip(f(x) + u, 0, 1)` with `u ~ U(−0.05, 0.05)` ([`noise`]). The
//!   figure of merit is the *expected* pull `E[clip(f(x) + u, 0, 1)]`, whose maximum `0.9875` is
//!   the dashed line of Figure 8.
//! - All policies run 55 pulls; UCBC, CAB1 and Zooming run 1000 in 1-D. Every random stream is
//!   derived from one seed ([`seeds`]): every policy sees the same functions and the same noise
//!   sequence, and two runs with the same seed give identical curves.
//! - No policy is told the horizon.
//! - CGB and GP-UCB use the learner's default GP (σ_a = 0.75, σ_s = 0.1, width 0.15) in 1-D and
//!   the bumps' mean standard deviation as width in 6-D; UCBC, CAB1 and Zooming were tuned on
//!   seed 1 (see each parameter's doc), and [`PolicyParams::with_textbook_baselines`] restores
//!   their authors' constants.

pub mod bumps;
pub mod cab1;
pub mod cgb;
pub mod figure;
pub mod gp_ucb;
pub mod grid;
pub mod harness;
pub mod initial_design;
pub mod noise;
pub mod output;
pub mod policy;
pub mod policy_kind;
pub mod random;
pub mod reward_function;
pub mod seeds;
pub mod spline;
pub mod summary;
pub mod ucb1;
pub mod ucbc;
pub mod zooming;

pub use harness::{BenchError, BenchmarkParams, BenchmarkResult, PolicyRuns, RunRecord, run};
pub use policy::{Convergence, Policy, PolicyError};
pub use policy_kind::{PolicyKind, PolicyParams};
