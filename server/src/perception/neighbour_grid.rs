//! A uniform hash grid over points for fixed-radius nearest-neighbour queries.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use nalgebra::Point3;

/// A multiplicative hash for packed cell keys: the default SipHash costs more than the rest of
/// a query here, and the keys come from our own geometry, not from an adversary.
#[derive(Default)]
struct CellHasher(u64);

impl Hasher for CellHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

type Cells = HashMap<u64, Vec<u32>, BuildHasherDefault<CellHasher>>;

/// Points bucketed into cubic cells of a fixed size.
pub struct NeighbourGrid {
    cell: f64,
    cells: Cells,
}

impl NeighbourGrid {
    /// Buckets `points` into cells of `cell` metres (> 0).
    pub fn new(points: impl Iterator<Item = Point3<f64>>, cell: f64) -> Self {
        let mut cells = Cells::default();
        for (i, p) in points.enumerate() {
            cells
                .entry(Self::packed(Self::key(&p, cell)))
                .or_default()
                .push(i as u32);
        }
        Self { cell, cells }
    }

    fn key(p: &Point3<f64>, cell: f64) -> [i32; 3] {
        [p.x, p.y, p.z].map(|c| (c / cell).floor() as i32)
    }

    /// Packs a cell index into 21 bits per axis (cells beyond ±2^20 alias, which only costs
    /// extra distance checks).
    fn packed(k: [i32; 3]) -> u64 {
        k.iter()
            .fold(0u64, |acc, &c| (acc << 21) | (c as u32 as u64 & 0x1f_ffff))
    }

    /// Calls `visit` with the index of every point in cells within `radius` of `p` (a superset
    /// of the points within `radius`; the caller checks distances).
    pub fn for_each_near(&self, p: &Point3<f64>, radius: f64, mut visit: impl FnMut(usize)) {
        let reach = (radius / self.cell).ceil() as i32;
        let [x, y, z] = Self::key(p, self.cell);
        for dx in -reach..=reach {
            for dy in -reach..=reach {
                for dz in -reach..=reach {
                    if let Some(bucket) = self.cells.get(&Self::packed([x + dx, y + dy, z + dz])) {
                        bucket.iter().for_each(|&i| visit(i as usize));
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_every_point_within_the_radius() {
        let points: Vec<Point3<f64>> = (0..200)
            .map(|i| {
                let t = i as f64 * 0.37;
                Point3::new(t.sin() * 0.1, (t * 1.3).cos() * 0.1, (t * 0.7).sin() * 0.1)
            })
            .collect();
        let grid = NeighbourGrid::new(points.iter().copied(), 0.02);
        let q = Point3::new(0.01, -0.02, 0.03);
        let mut found = Vec::new();
        grid.for_each_near(&q, 0.03, |i| found.push(i));
        for (i, p) in points.iter().enumerate() {
            if (p - q).norm() <= 0.03 {
                assert!(found.contains(&i), "point {i} missed");
            }
        }
    }
}
