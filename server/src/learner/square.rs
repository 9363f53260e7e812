//! A square matrix that grows by one row and column in place, for the GP's O(N²) tell.
//!
//! Resizing a column-major N × N matrix to N + 1 copies all of it into a fresh allocation; with
//! three such matrices at N = 2000 that is about 100 MB of memory traffic per observation, more
//! than the arithmetic of the update. Spare capacity (grown by half when it runs out) makes the
//! common step copy nothing: the spare rows and columns are kept zero, so a grown matrix gains a
//! zero row and column.

use nalgebra::{DMatrix, DMatrixView, DMatrixViewMut};

/// An N × N matrix inside a larger zero-padded buffer.
#[derive(Debug, Clone)]
pub(crate) struct Square {
    buf: DMatrix<f64>,
    n: usize,
}

impl Square {
    /// The 0 × 0 matrix.
    pub fn empty() -> Self {
        Self {
            buf: DMatrix::zeros(0, 0),
            n: 0,
        }
    }

    /// Takes a square matrix as it is (no spare capacity until it grows).
    pub fn from_matrix(m: DMatrix<f64>) -> Self {
        assert_eq!(m.nrows(), m.ncols(), "a square matrix");
        let n = m.nrows();
        Self { buf: m, n }
    }

    /// The matrix.
    pub fn view(&self) -> DMatrixView<'_, f64> {
        self.buf.view((0, 0), (self.n, self.n))
    }

    /// The matrix as a column-major slice with its buffer's column stride.
    pub fn columns(&self) -> crate::numeric::simd::ColMajor<'_> {
        crate::numeric::simd::ColMajor {
            data: self.buf.as_slice(),
            rows: self.n,
            cols: self.n,
            stride: self.buf.nrows(),
        }
    }

    /// Adds a zero last row and column and returns the grown matrix for writing.
    pub fn grow(&mut self) -> DMatrixViewMut<'_, f64> {
        let cap = self.buf.nrows();
        if self.n + 1 > cap {
            let cap = (cap + cap / 2).max(self.n + 1).max(16);
            let mut buf = DMatrix::zeros(cap, cap);
            buf.view_mut((0, 0), (self.n, self.n))
                .copy_from(&self.buf.view((0, 0), (self.n, self.n)));
            self.buf = buf;
        }
        self.n += 1;
        self.buf.view_mut((0, 0), (self.n, self.n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grown_matrix_keeps_its_entries_and_gains_zeros() {
        let mut s = Square::from_matrix(DMatrix::from_fn(3, 3, |i, j| (i * 3 + j) as f64 + 1.0));
        for step in 0..40 {
            let n = s.view().nrows();
            let mut m = s.grow();
            assert_eq!(m.shape(), (n + 1, n + 1));
            for i in 0..=n {
                assert_eq!(m[(i, n)], 0.0);
                assert_eq!(m[(n, i)], 0.0);
            }
            m[(n, n)] = step as f64;
            m[(n, 0)] = -1.0;
        }
        let v = s.view();
        assert_eq!(v.shape(), (43, 43));
        assert_eq!(v[(0, 0)], 1.0);
        assert_eq!(v[(2, 1)], 8.0);
        assert_eq!(v[(42, 42)], 39.0);
        assert_eq!(v[(42, 0)], -1.0);
        assert_eq!(v[(0, 42)], 0.0);
    }
}
