//! The merit landscape on a 1-D or 2-D slice through a point, for plots and the dashboard.

use super::cgb::Learner;
use super::error::{LearnerError, check_finite};
use serde::Serialize;

/// Largest number of grid points per axis.
pub const MAX_RESOLUTION: usize = 256;

/// μ, σ and M on a regular grid over one or two dimensions, the others held at `at`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Landscape {
    /// The dimensions varied (one or two).
    pub dims: Vec<usize>,
    /// The point the slice goes through.
    pub at: Vec<f64>,
    /// Grid coordinates along each varied dimension.
    pub axes: Vec<Vec<f64>>,
    /// Posterior mean, row-major with the first dimension fastest.
    pub mean: Vec<f64>,
    /// Latent standard deviation, same layout.
    pub std: Vec<f64>,
    /// Merit μ + κσ, same layout.
    pub merit: Vec<f64>,
}

/// Evaluates the landscape of `learner` on `resolution` points per varied dimension.
pub fn landscape(
    learner: &Learner,
    dims: &[usize],
    resolution: usize,
    at: &[f64],
) -> Result<Landscape, LearnerError> {
    let b = learner.bounds();
    if dims.is_empty() || dims.len() > 2 {
        return Err(LearnerError::OutOfRange {
            field: "dims",
            value: dims.len() as f64,
            min: 1.0,
            max: 2.0,
        });
    }
    if let Some(&d) = dims.iter().find(|&&d| d >= b.dim()) {
        return Err(LearnerError::OutOfRange {
            field: "dims",
            value: d as f64,
            min: 0.0,
            max: (b.dim() - 1) as f64,
        });
    }
    if dims.len() == 2 && dims[0] == dims[1] {
        return Err(LearnerError::OutOfRange {
            field: "dims",
            value: dims[1] as f64,
            min: 0.0,
            max: (b.dim() - 1) as f64,
        });
    }
    if !(2..=MAX_RESOLUTION).contains(&resolution) {
        return Err(LearnerError::OutOfRange {
            field: "resolution",
            value: resolution as f64,
            min: 2.0,
            max: MAX_RESOLUTION as f64,
        });
    }
    check_finite("at", at)?;
    b.check_point("at", at)?;
    let axes: Vec<Vec<f64>> = dims
        .iter()
        .map(|&d| {
            (0..resolution)
                .map(|i| b.lo(d) + b.range(d) * i as f64 / (resolution - 1) as f64)
                .collect()
        })
        .collect();
    let count = resolution.pow(dims.len() as u32);
    let gp = learner.gp();
    let points: Vec<_> = (0..count)
        .map(|k| {
            let mut x = at.to_vec();
            x[dims[0]] = axes[0][k % resolution];
            if dims.len() == 2 {
                x[dims[1]] = axes[1][k / resolution];
            }
            gp.scale(&x)
        })
        .collect();
    let kappa = learner.params().search.exploration;
    // Values only: the gradients a probe computes would be thrown away.
    let values = gp.predict_scaled(&points);
    Ok(Landscape {
        dims: dims.to_vec(),
        at: at.to_vec(),
        axes,
        mean: values.iter().map(|v| v.0).collect(),
        std: values.iter().map(|v| v.1.sqrt()).collect(),
        merit: values.iter().map(|v| v.0 + kappa * v.1.sqrt()).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learner::{Bounds, LearnerParams};

    #[test]
    fn slice_matches_point_predictions_and_rejects_bad_dims() {
        let b = Bounds::new(vec![[0.0, 1.0], [0.0, 2.0]]).unwrap();
        let mut l = Learner::new(b.clone(), LearnerParams::for_bounds(&b)).unwrap();
        l.tell(&[0.2, 1.0], 0.8).unwrap();
        let s = landscape(&l, &[0, 1], 5, &[0.5, 1.0]).unwrap();
        assert_eq!(s.mean.len(), 25);
        let (m, sd) = l.predict(&[0.25, 1.5]);
        assert!((s.mean[1 + 3 * 5] - m).abs() < 1e-12 && (s.std[1 + 3 * 5] - sd).abs() < 1e-12);
        assert!(landscape(&l, &[2], 5, &[0.5, 1.0]).is_err());
        assert!(landscape(&l, &[0, 0], 5, &[0.5, 1.0]).is_err());
        assert!(landscape(&l, &[0], 1, &[0.5, 1.0]).is_err());
        assert!(landscape(&l, &[0], 5, &[0.5]).is_err());
    }
}
