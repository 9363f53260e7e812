//! The names of the benchmark's policies and the construction of each from its parameters.

use rand_chacha::ChaCha8Rng;

use super::cab1::{Cab1, Cab1Params};
use super::cgb::{Cgb, CgbParams};
use super::gp_ucb::{GpUcb, GpUcbParams};
use super::policy::{Policy, PolicyError};
use super::random::UniformRandom;
use super::ucbc::{Ucbc, UcbcParams};
use super::zooming::{Zooming, ZoomingParams};

/// One of the benchmark's policies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PolicyKind {
    /// Continuum Gaussian Bandits, the paper's policy.
    Cgb,
    /// GP-UCB on the same Gaussian process.
    GpUcb,
    /// UCB over regular intervals.
    Ucbc,
    /// UCB1 over a grid refined on a doubling schedule.
    Cab1,
    /// The zooming algorithm.
    Zooming,
    /// Uniform random arms.
    Random,
}

impl PolicyKind {
    /// Every policy, in the order of the table.
    pub const ALL: [PolicyKind; 6] = [
        PolicyKind::Ucbc,
        PolicyKind::Cab1,
        PolicyKind::Zooming,
        PolicyKind::GpUcb,
        PolicyKind::Random,
        PolicyKind::Cgb,
    ];

    /// The name used in tables, figures and files.
    pub fn label(self) -> &'static str {
        match self {
            PolicyKind::Cgb => "CGB",
            PolicyKind::GpUcb => "GP-UCB",
            PolicyKind::Ucbc => "UCBC",
            PolicyKind::Cab1 => "CAB1",
            PolicyKind::Zooming => "Zooming",
            PolicyKind::Random => "Random",
        }
    }

    /// A number that keeps each policy's random stream apart from the others'.
    pub fn stream(self) -> u64 {
        match self {
            PolicyKind::Cgb => 0,
            PolicyKind::GpUcb => 1,
            PolicyKind::Ucbc => 2,
            PolicyKind::Cab1 => 3,
            PolicyKind::Zooming => 4,
            PolicyKind::Random => 5,
        }
    }
}

/// The parameters of every policy.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PolicyParams {
    /// CGB.
    pub cgb: CgbParams,
    /// GP-UCB.
    pub gp_ucb: GpUcbParams,
    /// UCBC.
    pub ucbc: UcbcParams,
    /// CAB1.
    pub cab1: Cab1Params,
    /// Zooming.
    pub zooming: ZoomingParams,
}

impl PolicyParams {
    /// Defaults for a benchmark in `dims` dimensions whose Gaussian-process policies use the
    /// kernel length scale `kernel_width` on every coordinate and the noise standard deviation
    /// `noise_std`.
    pub fn for_gp(dims: usize, kernel_width: f64, noise_std: f64) -> Self {
        let widths = vec![kernel_width; dims];
        Self {
            cgb: CgbParams {
                initial_points: 4,
                kernel_widths: widths.clone(),
                noise_std,
            },
            gp_ucb: GpUcbParams {
                initial_points: 4,
                kernel_widths: widths,
                noise_std,
                delta: 0.1,
                grid_per_dim: 1000.0,
                beta_divisor: 5.0,
            },
            ucbc: UcbcParams::default(),
            cab1: Cab1Params::default(),
            zooming: ZoomingParams::default(),
        }
    }

    /// The baselines with their authors' constants instead of the tuned ones: UCB1's
    /// exploration constant 2 for UCBC and CAB1, Kleinberg's grid rule `c = 1` for CAB1, and the
    /// confidence radius constant 8 of Kleinberg, Slivkins & Upfal for Zooming (its metric scale,
    /// which the authors leave to the problem, stays at the tuned 5).
    pub fn with_textbook_baselines(mut self) -> Self {
        self.ucbc.exploration = 2.0;
        self.cab1.exploration = 2.0;
        self.cab1.grid_scale = 1.0;
        self.zooming.radius_constant = 8.0;
        self
    }

    /// A fresh policy of `kind` on `[0, 1]^dims` with its own random stream.
    ///
    /// # Errors
    /// If the learner behind CGB or GP-UCB rejects its parameters.
    pub fn build(
        &self,
        kind: PolicyKind,
        dims: usize,
        rng: ChaCha8Rng,
    ) -> Result<Box<dyn Policy>, PolicyError> {
        Ok(match kind {
            PolicyKind::Cgb => Box::new(Cgb::new(dims, &self.cgb, rng)?),
            PolicyKind::GpUcb => Box::new(GpUcb::new(dims, &self.gp_ucb, rng)?),
            PolicyKind::Ucbc => Box::new(Ucbc::new(dims, &self.ucbc, rng)),
            PolicyKind::Cab1 => Box::new(Cab1::new(dims, &self.cab1, rng)),
            PolicyKind::Zooming => Box::new(Zooming::new(dims, &self.zooming, rng)),
            PolicyKind::Random => Box::new(UniformRandom::new(dims, rng)),
        })
    }
}
