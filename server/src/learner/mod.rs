//! The Continuum Gaussian Bandits (CGB) learner: Gaussian-process reward model and mode search.
