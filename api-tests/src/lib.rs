//! Helpers for black-box tests of the GraspLab HTTP API: start the real binary on a free port.
