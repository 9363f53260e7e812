//! UCB1 (Auer, Cesa-Bianchi & Fischer 2002) over a finite set of arms, the discrete core of the
//! discretising policies.

use rand::Rng;
use rand::seq::SliceRandom;

/// Counts and reward sums of `K` discrete arms with the UCB1 index
/// `mean_i + sqrt(exploration · ln t / n_i)`.
///
/// Every arm is played once before any is replayed, in a random order drawn at construction, so
/// that no corner of the space is favoured; the index of an unplayed arm is infinite.
#[derive(Debug, Clone)]
pub struct Ucb1 {
    counts: Vec<u32>,
    sums: Vec<f64>,
    /// Rank of each arm in the initial round; smaller is played first.
    rank: Vec<u32>,
    total: u64,
    exploration: f64,
}

impl Ucb1 {
    /// `arms` fresh arms with the exploration constant (`2` is UCB1's).
    ///
    /// # Panics
    /// If `arms` is 0 or exceeds `u32::MAX` (a bug in the caller).
    pub fn new(arms: usize, exploration: f64, rng: &mut impl Rng) -> Self {
        assert!(arms > 0 && arms <= u32::MAX as usize);
        let mut rank: Vec<u32> = (0..arms as u32).collect();
        rank.shuffle(rng);
        Self {
            counts: vec![0; arms],
            sums: vec![0.0; arms],
            rank,
            total: 0,
            exploration,
        }
    }

    /// Number of arms.
    pub fn len(&self) -> usize {
        self.counts.len()
    }

    /// Always false: there is at least one arm.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The arm with the largest index. The whole set is scanned, as UCB1 prescribes, so the
    /// cost per pull grows with the number of arms.
    pub fn select(&self) -> usize {
        let log_t = ((self.total + 1) as f64).ln();
        let mut best = 0;
        let mut best_key = (f64::NEG_INFINITY, u32::MAX);
        for i in 0..self.counts.len() {
            let n = self.counts[i];
            let index = if n == 0 {
                f64::INFINITY
            } else {
                let n = f64::from(n);
                self.sums[i] / n + (self.exploration * log_t / n).sqrt()
            };
            // Among equal indices (the unplayed arms) the smaller rank wins.
            let key = (index, self.rank[i]);
            if key.0 > best_key.0 || (key.0 == best_key.0 && key.1 < best_key.1) {
                best = i;
                best_key = key;
            }
        }
        best
    }

    /// Records a reward of arm `i`.
    pub fn update(&mut self, i: usize, reward: f64) {
        self.counts[i] += 1;
        self.sums[i] += reward;
        self.total += 1;
    }

    /// Number of pulls of arm `i`.
    pub fn count(&self, i: usize) -> u32 {
        self.counts[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn every_arm_is_played_once_before_any_repeats() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut ucb = Ucb1::new(7, 2.0, &mut rng);
        for _ in 0..7 {
            let i = ucb.select();
            assert_eq!(ucb.count(i), 0);
            ucb.update(i, 0.5);
        }
        assert!((0..7).all(|i| ucb.count(i) == 1));
    }

    #[test]
    fn ucb1_concentrates_on_the_best_arm() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let means = [0.2, 0.8, 0.5];
        let mut ucb = Ucb1::new(3, 2.0, &mut rng);
        for _ in 0..2000 {
            let i = ucb.select();
            let r = (means[i] + rng.random_range(-0.1..0.1f64)).clamp(0.0, 1.0);
            ucb.update(i, r);
        }
        assert!(
            ucb.count(1) > 1500,
            "{:?}",
            (0..3).map(|i| ucb.count(i)).collect::<Vec<_>>()
        );
    }
}
