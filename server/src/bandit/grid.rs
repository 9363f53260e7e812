//! Regular grids on the unit cube, shared by the discretising policies.

/// A regular grid of `per_dim^dims` cells on `[0, 1]^dims`, cells numbered with the first
/// coordinate varying fastest.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Grid {
    dims: usize,
    per_dim: usize,
}

impl Grid {
    /// A grid of `per_dim` cells along each of `dims` coordinates; `None` if either is 0 or the
    /// cell count does not fit in `usize`.
    pub fn new(dims: usize, per_dim: usize) -> Option<Self> {
        if dims == 0 || per_dim == 0 {
            return None;
        }
        per_dim.checked_pow(u32::try_from(dims).ok()?)?;
        Some(Self { dims, per_dim })
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.per_dim.pow(self.dims as u32)
    }

    /// Number of coordinates.
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// Cells along each coordinate.
    pub fn per_dim(&self) -> usize {
        self.per_dim
    }

    /// The lower corner of cell `index` plus `offset[j]` cell widths along coordinate `j`
    /// (`offset` of 0.5 is the cell centre).
    pub fn point(&self, index: usize, offset: impl Fn(usize) -> f64) -> Vec<f64> {
        let k = self.per_dim as f64;
        let mut rest = index;
        (0..self.dims)
            .map(|j| {
                let c = rest % self.per_dim;
                rest /= self.per_dim;
                ((c as f64 + offset(j)) / k).clamp(0.0, 1.0)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_centres_tile_the_cube() {
        let g = Grid::new(2, 3).unwrap();
        assert_eq!(g.cells(), 9);
        assert_eq!(g.point(0, |_| 0.5), vec![1.0 / 6.0, 1.0 / 6.0]);
        assert_eq!(g.point(5, |_| 0.0), vec![2.0 / 3.0, 1.0 / 3.0]);
        assert!(Grid::new(6, 1 << 20).is_none());
    }
}
