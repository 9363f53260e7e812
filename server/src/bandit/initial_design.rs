//! The equispaced starting arms that CGB and GP-UCB pull before their model takes over.

use rand::Rng;
use rand::seq::SliceRandom;

/// `count` arms at the levels `(k + 1/2) / count` of every coordinate. In 1-D these are the
/// paper's "4 equispaced points" (1/8, 3/8, 5/8, 7/8 for 4); in more dimensions each coordinate
/// takes every level once, in a random order per coordinate (a Latin hypercube on the levels).
pub fn equispaced(dims: usize, count: usize, rng: &mut impl Rng) -> Vec<Vec<f64>> {
    let levels: Vec<f64> = (0..count)
        .map(|k| (k as f64 + 0.5) / count as f64)
        .collect();
    let columns: Vec<Vec<f64>> = (0..dims)
        .map(|j| {
            let mut c = levels.clone();
            if j > 0 {
                c.shuffle(rng);
            }
            c
        })
        .collect();
    (0..count)
        .map(|k| columns.iter().map(|c| c[k]).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn one_dimensional_design_is_equispaced() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let xs = equispaced(1, 4, &mut rng);
        assert_eq!(xs, vec![vec![0.125], vec![0.375], vec![0.625], vec![0.875]]);
    }

    #[test]
    fn each_coordinate_takes_every_level_once() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let xs = equispaced(6, 4, &mut rng);
        for j in 0..6 {
            let mut c: Vec<f64> = xs.iter().map(|x| x[j]).collect();
            c.sort_by(f64::total_cmp);
            assert_eq!(c, vec![0.125, 0.375, 0.625, 0.875]);
        }
    }
}
