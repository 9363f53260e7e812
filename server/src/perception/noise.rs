//! The stereo system's imperfections: Gaussian noise on position and direction, and drop-outs.

use nalgebra::{Point3, Vector3};
use rand::Rng;
use rand_distr::{Distribution, Normal, StandardNormal};

use super::ecvd::Ecvd;
use super::edge_point::orthonormal_pair;
use crate::scene::EcvdSettings;

/// The descriptor a noisy edge system reports for a true edge point, or `None` when it drops
/// it. Always draws the same number of random values, so one drop-out does not shift the noise
/// of every later descriptor.
pub fn perturb(
    position: Point3<f64>,
    direction: Vector3<f64>,
    settings: &EcvdSettings,
    rng: &mut impl Rng,
) -> Option<Ecvd> {
    let dropped = rng.random::<f64>() < settings.dropout;
    let offset: Vector3<f64> = Vector3::from_fn(|_, _| StandardNormal.sample(rng));
    let angle = Normal::new(0.0, settings.direction_noise.max(0.0))
        .expect("validated noise is finite")
        .sample(rng);
    let azimuth = rng.random::<f64>() * std::f64::consts::TAU;
    if dropped {
        return None;
    }
    // Tilt the direction by `angle` towards a random perpendicular.
    let d = direction.normalize();
    let (u, v) = orthonormal_pair(&d);
    let perpendicular = u * azimuth.cos() + v * azimuth.sin();
    let noisy_direction = d * angle.cos() + perpendicular * angle.sin();
    Ecvd::new(position + offset * settings.position_noise, noisy_direction).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn noise_has_the_configured_spread_and_dropout_rate() {
        let settings = EcvdSettings {
            position_noise: 0.002,
            direction_noise: 0.05,
            dropout: 0.25,
            ..Default::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let n = 4000;
        let kept: Vec<Ecvd> = (0..n)
            .filter_map(|_| perturb(Point3::origin(), Vector3::z(), &settings, &mut rng))
            .collect();
        let rate = 1.0 - kept.len() as f64 / n as f64;
        assert!((rate - 0.25).abs() < 0.03, "dropout rate {rate}");
        let var = kept
            .iter()
            .map(|e| e.position().coords.norm_squared())
            .sum::<f64>()
            / kept.len() as f64
            / 3.0;
        assert!(
            (var.sqrt() - 0.002).abs() < 0.0002,
            "position sd {}",
            var.sqrt()
        );
        let angle = kept
            .iter()
            .map(|e| e.direction().z.clamp(-1.0, 1.0).acos().powi(2))
            .sum::<f64>()
            / kept.len() as f64;
        assert!(
            (angle.sqrt() - 0.05).abs() < 0.005,
            "direction sd {}",
            angle.sqrt()
        );
    }
}
