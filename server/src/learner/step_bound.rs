//! Local upper bounds on the merit's second derivative, which make the step of Eq. (2) safe.
//!
//! All bounds are along a unit direction in scaled coordinates (`z_i = x_i / width_i`), where
//! the kernel is `σ_a² exp(−½‖z − z_j‖²)`, and hold for every point within `reach` of the
//! current point.
//!
//! **The mean.** Along a unit direction e, with `r = z − z_j` and `a = eᵀr`, one kernel term
//! has `∂²k/∂t² = (a² − 1) k`. Since `0 ≤ a² ≤ ρ² = ‖r‖²`,
//! `|∂²k/∂t²| ≤ σ_a² max(1, ρ² − 1) exp(−ρ²/2)`. This is tighter than the paper's
//! `σ_a² exp(−ρ²/6)`, which is also valid in scaled coordinates (in input coordinates both need
//! the factor `eᵀWe` that the paper omits: here it is 1). Summing over terms with weights `|α_j|`
//! bounds `|μ''|` (the superposition of Section 2.4). A second, global bound comes from the
//! RKHS: `μ = Σ α_j k(·, z_j)` has norm `‖μ‖² = αᵀKα`, and `|μ''| ≤ ‖μ‖ √(∂⁴k(0)) = √3 σ_a ‖μ‖`.
//! The smaller of the two is used.
//!
//! **The standard deviation.** The posterior is a GP whose covariance is dominated by the
//! prior's, so along e the posterior variances of f, f′ and f″ are at most σ_a², σ_a² and 3σ_a².
//! With `σ = √v`, `σ″ = (Cov[f″, f] + Var[f′])/σ − Cov[f′, f]²/σ³`. By Cauchy–Schwarz
//! `|Cov[f″, f]| ≤ √3 σ_a σ` and `0 ≤ Var[f′]/σ − Cov[f′, f]²/σ³ ≤ σ_a²/σ`, hence
//! `|σ″| ≤ √3 σ_a + σ_a²/σ`. This keeps the negative term of σ″ that the paper's
//! `q(σ²)/√p(σ²)` drops. The same argument gives `|σ′| ≤ σ_a`, so within `reach` of a point
//! with standard deviation σ₀ the standard deviation stays above `σ₀ − σ_a·reach`; the search
//! limits its reach to `σ₀ / (2σ_a)` so that the lower bound p(σ) is at least σ₀/2.

use crate::numeric::{Exponential, Plain};

/// `max(1, s − 1) exp(−s/2)` for `s = ρ²`: the kernel curvature profile.
#[inline(always)]
fn curvature_profile<E: Exponential>(s: f64) -> f64 {
    // Both vectorisable exponentials are within a few ulp of the true one; the factor makes
    // the bound an upper bound of the exact profile all the same.
    (s - 1.0).max(1.0) * E::exp(-0.5 * s) * (1.0 + 1e-14)
}

/// Upper bound on `|∂²k/∂t²| / σ_a²` of one kernel term, along any unit direction, over every
/// point within `reach` of a point at distance `rho` from the term's centre.
#[inline(always)]
pub fn kernel_curvature_bound(rho: f64, reach: f64) -> f64 {
    kernel_curvature_bound_with::<Plain>(rho, reach)
}

/// [`kernel_curvature_bound`] with the exponential `E`.
#[inline(always)]
fn kernel_curvature_bound_with<E: Exponential>(rho: f64, reach: f64) -> f64 {
    // The profile falls on [0, 2], rises on [2, 3] and falls after 3: its supremum over
    // [s_lo, s_hi] is at s_lo or at the local peak s = 3 clamped into the interval. Both are
    // computed and the right one selected without branches, so that the sum over the stored
    // inputs vectorises.
    let near = rho - reach;
    let s_lo = near * near;
    let at_lo = curvature_profile::<E>(s_lo);
    let s_hi = (rho + reach).powi(2);
    let at_hi = curvature_profile::<E>(s_hi.min(3.0));
    // Past the peak, or where [s_lo, s_hi] lies where the profile falls: s_lo.
    let at_lo_only = (s_lo >= 3.0) | (s_hi <= 2.0);
    let bound = if at_lo_only { at_lo } else { at_lo.max(at_hi) };
    // Within the reach of the centre, where the profile takes its global maximum 1.
    if near <= 0.0 { 1.0 } else { bound }
}

/// Upper bound on |μ''| along any unit direction within `reach` of a point whose squared
/// distances to the stored inputs are `sq_dist`, given the weights α and the RKHS norm ‖μ‖,
/// with the exponential `E`.
#[inline(always)]
pub fn mean_curvature_bound<E: Exponential>(
    signal_var: f64,
    alpha: &[f64],
    sq_dist: &[f64],
    reach: f64,
    rkhs_norm: f64,
) -> f64 {
    const BLOCK: usize = 64;
    let global = 3f64.sqrt() * signal_var.sqrt() * rkhs_norm;
    // The terms are not negative, so their running sum never falls: once it passes the global
    // bound, that one wins, and checking after each block of terms instead of each term
    // changes nothing. The terms of a block are computed together (vectorised), then summed
    // in order.
    let cap = global / signal_var;
    let mut local = 0.0;
    let mut terms = [0.0; BLOCK];
    for (a, q) in alpha.chunks(BLOCK).zip(sq_dist.chunks(BLOCK)) {
        for ((t, a), q) in terms.iter_mut().zip(a).zip(q) {
            *t = a.abs() * kernel_curvature_bound_with::<E>(q.sqrt(), reach);
        }
        for t in &terms[..a.len()] {
            local += t;
        }
        if local > cap {
            return global;
        }
    }
    (local * signal_var).min(global)
}

/// Upper bound on |σ''| along any unit direction where σ stays at or above `std_floor > 0`.
pub fn std_curvature_bound(signal_std: f64, std_floor: f64) -> f64 {
    3f64.sqrt() * signal_std + signal_std * signal_std / std_floor
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::Fused;

    #[test]
    fn kernel_bound_dominates_the_true_second_derivative() {
        // In 2-D, sample directions and offsets; the true second derivative along e is
        // ((eᵀr)² − 1) exp(−‖r‖²/2).
        for i in 0..200 {
            let angle = i as f64 * 0.37;
            let e = [angle.cos(), angle.sin()];
            for j in 0..60 {
                let r = [j as f64 * 0.07 - 0.3, (j as f64 * 0.13).sin() * 2.0];
                let rho = (r[0] * r[0] + r[1] * r[1]).sqrt();
                let a = e[0] * r[0] + e[1] * r[1];
                let truth = ((a * a - 1.0) * (-0.5 * rho * rho).exp()).abs();
                assert!(truth <= kernel_curvature_bound(rho, 0.0) + 1e-12);
                assert!(truth <= kernel_curvature_bound_with::<Fused>(rho, 0.0) + 1e-12);
                // The paper's bound, valid in scaled coordinates.
                assert!(truth <= (-rho * rho / 6.0).exp() + 1e-12);
            }
        }
    }

    /// The bound as first written, with a branch (and one exponential) per case.
    fn kernel_curvature_bound_by_cases(rho: f64, reach: f64) -> f64 {
        let near = rho - reach;
        if near <= 0.0 {
            return 1.0;
        }
        let s_lo = near * near;
        let at_lo = curvature_profile::<Plain>(s_lo);
        if s_lo >= 3.0 {
            return at_lo;
        }
        let s_hi = (rho + reach).powi(2);
        if s_hi <= 2.0 {
            return at_lo;
        }
        at_lo.max(curvature_profile::<Plain>(s_hi.min(3.0)))
    }

    #[test]
    fn the_branch_free_kernel_bound_equals_the_bound_by_cases() {
        for i in 0..4000 {
            let rho = i as f64 * 0.0013;
            for reach in [0.0, 1e-3, 0.05, 0.3, 0.7, 1.2, 2.5] {
                let (a, b) = (
                    kernel_curvature_bound(rho, reach),
                    kernel_curvature_bound_by_cases(rho, reach),
                );
                assert_eq!(a.to_bits(), b.to_bits(), "rho {rho}, reach {reach}");
            }
        }
    }

    #[test]
    fn the_blocked_sum_equals_the_sum_with_a_check_per_term() {
        let mut seed = 5u64;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for n in [1usize, 7, 64, 65, 200, 1000] {
            for rkhs_norm in [1e-3, 0.05, 0.4, 3.0, 100.0] {
                let alpha: Vec<f64> = (0..n).map(|_| 4.0 * next() - 2.0).collect();
                let sq: Vec<f64> = (0..n).map(|_| 30.0 * next()).collect();
                let (sv, reach): (f64, f64) = (0.5625, 0.2);
                let global = 3f64.sqrt() * sv.sqrt() * rkhs_norm;
                let mut local = 0.0;
                let mut expected = None;
                for (a, q) in alpha.iter().zip(&sq) {
                    local += a.abs() * kernel_curvature_bound_by_cases(q.sqrt(), reach);
                    if local > global / sv {
                        expected = Some(global);
                        break;
                    }
                }
                let expected = expected.unwrap_or((local * sv).min(global));
                let got = mean_curvature_bound::<Plain>(sv, &alpha, &sq, reach, rkhs_norm);
                assert_eq!(got.to_bits(), expected.to_bits(), "n {n}, ‖μ‖ {rkhs_norm}");
            }
        }
    }

    #[test]
    fn reach_only_loosens_the_kernel_bound() {
        for k in 0..100 {
            let rho = k as f64 * 0.05;
            let tight = kernel_curvature_bound(rho, 0.0);
            assert!(kernel_curvature_bound(rho, 0.3) >= tight);
            // Every point of the region is covered.
            for m in 0..=10 {
                let r = (rho - 0.3 + 0.06 * m as f64).max(0.0);
                assert!(kernel_curvature_bound(r, 0.0) <= kernel_curvature_bound(rho, 0.3) + 1e-15);
            }
        }
    }

    #[test]
    fn std_bound_dominates_a_numerical_second_derivative() {
        use crate::learner::gp::Gp;
        let mut gp = Gp::new(0.75, 0.1, vec![1.0]);
        for (x, r) in [(0.0, 0.5), (0.3, 0.1), (1.1, 0.9), (1.15, 0.8)] {
            gp.push(&[x], r);
        }
        let h = 1e-4;
        for i in 0..400 {
            let x = -1.0 + i as f64 * 0.01;
            let s = |x: f64| gp.predict(&[x]).1;
            let second = (s(x + h) - 2.0 * s(x) + s(x - h)) / (h * h);
            assert!(
                second.abs() <= std_curvature_bound(0.75, s(x)) + 1e-3,
                "x = {x}"
            );
        }
    }
}
