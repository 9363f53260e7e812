//! Axis-aligned action bounds, checked once at construction (finite, lo < hi per dimension).

use super::error::{LearnerError, check_finite};
use serde::{Deserialize, Serialize};

/// A box of admissible actions: one `[lo, hi]` interval per dimension with `lo < hi`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<[f64; 2]>", into = "Vec<[f64; 2]>")]
pub struct Bounds {
    intervals: Vec<[f64; 2]>,
}

impl Bounds {
    /// Checks and wraps one `[lo, hi]` per dimension.
    pub fn new(intervals: Vec<[f64; 2]>) -> Result<Self, LearnerError> {
        if intervals.is_empty() {
            return Err(LearnerError::NoDimensions);
        }
        for (dim, &[lo, hi]) in intervals.iter().enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(LearnerError::BadBound { dim, lo, hi });
            }
        }
        Ok(Self { intervals })
    }

    /// Number of dimensions.
    pub fn dim(&self) -> usize {
        self.intervals.len()
    }

    /// Low end of dimension `i`.
    pub fn lo(&self, i: usize) -> f64 {
        self.intervals[i][0]
    }

    /// High end of dimension `i`.
    pub fn hi(&self, i: usize) -> f64 {
        self.intervals[i][1]
    }

    /// Width `hi - lo` of dimension `i` (always positive).
    pub fn range(&self, i: usize) -> f64 {
        self.hi(i) - self.lo(i)
    }

    /// The centre of the box: where the learner asks first when it has no data. Halving each end
    /// first cannot overflow, and rounding keeps the sum between two representable ends.
    pub fn centre(&self) -> Vec<f64> {
        let mut c: Vec<f64> = self
            .intervals
            .iter()
            .map(|[lo, hi]| 0.5 * lo + 0.5 * hi)
            .collect();
        self.clamp(&mut c);
        c
    }

    /// Clamps a point of this box's dimension into the box, in input coordinates. Every point the
    /// learner reports goes through here last: a point computed in scaled coordinates and
    /// unscaled can land one rounding step outside an end that is not exactly representable
    /// after scaling ((0.18 / 0.67) · 0.67 = 0.18000000000000002), and `tell` would refuse it.
    pub fn clamp(&self, x: &mut [f64]) {
        for (v, &[lo, hi]) in x.iter_mut().zip(&self.intervals) {
            *v = v.clamp(lo, hi);
        }
    }

    /// The intervals, one `[lo, hi]` per dimension.
    pub fn intervals(&self) -> &[[f64; 2]] {
        &self.intervals
    }

    /// Checks that `x` has this box's dimension, is finite and lies inside the box.
    pub fn check_point(&self, field: &'static str, x: &[f64]) -> Result<(), LearnerError> {
        if x.len() != self.dim() {
            return Err(LearnerError::WrongDimension {
                field,
                expected: self.dim(),
                got: x.len(),
            });
        }
        check_finite(field, x)?;
        for (dim, (&value, &[lo, hi])) in x.iter().zip(&self.intervals).enumerate() {
            if value < lo || value > hi {
                return Err(LearnerError::OutOfBounds {
                    field,
                    dim,
                    value,
                    lo,
                    hi,
                });
            }
        }
        Ok(())
    }
}

impl TryFrom<Vec<[f64; 2]>> for Bounds {
    type Error = LearnerError;
    fn try_from(intervals: Vec<[f64; 2]>) -> Result<Self, Self::Error> {
        Self::new(intervals)
    }
}

impl From<Bounds> for Vec<[f64; 2]> {
    fn from(b: Bounds) -> Self {
        b.intervals
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_need_lo_below_hi() {
        assert!(Bounds::new(vec![[0.0, 1.0], [2.0, 2.0]]).is_err());
        assert!(Bounds::new(vec![[0.0, f64::NAN]]).is_err());
        assert!(Bounds::new(vec![]).is_err());
        let b = Bounds::new(vec![[0.0, 1.0], [-2.0, 2.0]]).unwrap();
        assert_eq!(b.centre(), vec![0.5, 0.0]);
    }

    #[test]
    fn points_unscaled_past_an_end_are_clamped_onto_it() {
        let b = Bounds::new(vec![[-0.16, 0.18], [0.04, 0.25]]).unwrap();
        let mut x = vec![(0.18 / 0.67) * 0.67, 0.1];
        assert!(b.check_point("x", &x).is_err());
        b.clamp(&mut x);
        assert_eq!(x, vec![0.18, 0.1]);
        assert!(b.check_point("x", &b.centre()).is_ok());
        let huge = Bounds::new(vec![[-f64::MAX, f64::MAX]]).unwrap();
        assert_eq!(huge.centre(), vec![0.0]);
    }

    #[test]
    fn check_point_names_the_problem() {
        let b = Bounds::new(vec![[0.0, 1.0]]).unwrap();
        assert!(matches!(
            b.check_point("x", &[0.5, 0.5]),
            Err(LearnerError::WrongDimension { got: 2, .. })
        ));
        assert!(matches!(
            b.check_point("x", &[1.5]),
            Err(LearnerError::OutOfBounds { dim: 0, .. })
        ));
        assert!(b.check_point("x", &[f64::INFINITY]).is_err());
        assert!(b.check_point("x", &[1.0]).is_ok());
    }
}
