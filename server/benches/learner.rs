//! Criterion benchmark of the learner's ask.
fn main() {}
