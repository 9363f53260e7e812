//! Derivation of independent, reproducible random streams from the benchmark seed.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The purpose of a random stream; each gets its own seed so that adding a policy or a function
/// never shifts the numbers another one sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// The control points (or bumps) of reward function `index`.
    Function,
    /// The noise of the pulls on reward function `index`; every policy replays the same stream.
    Noise,
    /// The internal randomness of policy number `policy` on reward function `index`.
    Policy(u64),
}

/// A ChaCha8 generator for `stream` of item `index` under the benchmark `seed`.
pub fn rng_for(seed: u64, stream: Stream, index: u64) -> ChaCha8Rng {
    let tag = match stream {
        Stream::Function => 1,
        Stream::Noise => 2,
        Stream::Policy(p) => 16 + p,
    };
    ChaCha8Rng::seed_from_u64(mix(mix(mix(seed) ^ tag) ^ index))
}

/// SplitMix64's finaliser: a bijective hash that decorrelates nearby seeds.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u64 = rng_for(1, Stream::Noise, 3).random();
        let b: u64 = rng_for(1, Stream::Noise, 3).random();
        let c: u64 = rng_for(1, Stream::Noise, 4).random();
        let d: u64 = rng_for(1, Stream::Function, 3).random();
        let e: u64 = rng_for(1, Stream::Policy(0), 3).random();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
        assert_ne!(a, e);
    }
}
