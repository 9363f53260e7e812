//! The commands of the `grasplab` binary beyond `serve`: each parses its options, calls the
//! library and returns what to print.

pub mod bench_bandits;
pub mod bench_grasp;
pub mod bench_reach;
pub mod bench_sim;
pub mod driver;
pub mod grasp;
pub mod rerun_sinks;
pub mod run;
