//! The monotone mode search of Sections 2.3–2.5: every start climbs the merit μ + κσ.
//!
//! Each step moves along the projected merit gradient by `s = g / u` (Eq. 2), where u bounds
//! the merit's second derivative within the step's reach ([`super::step_bound`]), so the merit
//! cannot fall; steps are at most `max_step` long and stop at the action bounds. Because the
//! bound is loose where many kernel terms overlap, the search also tries the step stretched by a
//! factor λ (doubling while it pays, up to `max_stretch`) and keeps it only when the merit gained
//! at least what the guaranteed step would have gained; otherwise it takes the guaranteed step.
//! Every accepted move therefore raises the merit, and a step that rounding made worse is
//! halved rather than taken.
//!
//! All starts advance together: each round evaluates every active start's proposal in one
//! batch, which the GP computes as parallel matrix products.

use super::bounds::Bounds;
use super::gp::{Gp, Probe};
use super::params::SearchParams;
use super::step_bound::{mean_curvature_bound, std_curvature_bound};
use nalgebra::DVector;

/// One local maximum of the merit, in input coordinates.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Maximum {
    /// Location of the maximum, in input coordinates.
    pub x: Vec<f64>,
    /// Posterior mean μ at `x`.
    pub mean: f64,
    /// Latent standard deviation σ at `x`.
    pub std: f64,
    /// Merit μ + κσ at `x`.
    pub merit: f64,
    /// True when the projected gradient fell below the tolerance (false: iteration cap or stall).
    pub converged: bool,
    /// Number of starts whose ascent ended here.
    pub starts: usize,
}

/// Search statistics, for benchmarks and logs.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct SearchStats {
    /// Number of starts.
    pub starts: usize,
    /// Number of accepted steps, over all starts.
    pub steps: usize,
    /// Number of merit evaluations, over all starts.
    pub evaluations: usize,
}

/// The merit and its gradient in scaled coordinates at one probed point.
#[derive(Debug, Clone)]
pub(crate) struct MeritPoint {
    pub z: DVector<f64>,
    pub mean: f64,
    pub std: f64,
    pub merit: f64,
    pub grad: DVector<f64>,
}

impl MeritPoint {
    fn new(z: DVector<f64>, p: Probe, kappa: f64, std_floor: f64) -> Self {
        let std = p.std();
        // ∂σ = ∂σ² / (2σ); σ stays positive in any model with noise, the floor only guards
        // against division by zero in degenerate input.
        let grad = &p.grad_mean + &p.grad_var * (kappa / (2.0 * std.max(std_floor)));
        Self {
            z,
            mean: p.mean,
            std,
            merit: p.mean + kappa * std,
            grad,
        }
    }
}

/// Box in scaled coordinates.
struct ScaledBox {
    lo: DVector<f64>,
    hi: DVector<f64>,
}

impl ScaledBox {
    fn new(gp: &Gp, bounds: &Bounds) -> Self {
        let w = gp.widths();
        Self {
            lo: DVector::from_fn(bounds.dim(), |i, _| bounds.lo(i) / w[i]),
            hi: DVector::from_fn(bounds.dim(), |i, _| bounds.hi(i) / w[i]),
        }
    }

    /// The gradient with the components that point out of the box at an active bound removed.
    fn project(&self, z: &DVector<f64>, g: &DVector<f64>) -> DVector<f64> {
        DVector::from_fn(z.len(), |i, _| {
            let at_lo = z[i] <= self.lo[i] && g[i] < 0.0;
            let at_hi = z[i] >= self.hi[i] && g[i] > 0.0;
            if at_lo || at_hi { 0.0 } else { g[i] }
        })
    }

    /// Largest t with z + t e inside the box.
    fn max_travel(&self, z: &DVector<f64>, e: &DVector<f64>) -> f64 {
        let mut t = f64::INFINITY;
        for i in 0..z.len() {
            if e[i] > 0.0 {
                t = t.min((self.hi[i] - z[i]) / e[i]);
            } else if e[i] < 0.0 {
                t = t.min((self.lo[i] - z[i]) / e[i]);
            }
        }
        t.max(0.0)
    }

    fn clamp(&self, z: &mut DVector<f64>) {
        for i in 0..z.len() {
            z[i] = z[i].clamp(self.lo[i], self.hi[i]);
        }
    }
}

/// The state of one start's ascent.
struct Ascent {
    at: MeritPoint,
    /// Stretch factor of the next proposal (1: the guaranteed step; below 1: halving after a
    /// rounding failure of the guaranteed step).
    stretch: f64,
    iterations: usize,
    done: bool,
    converged: bool,
    /// The pending proposal: where, and the merit gain the guaranteed step promises.
    proposal: Option<(DVector<f64>, f64)>,
}

/// Shared quantities of one search.
struct Context<'a> {
    gp: &'a Gp,
    params: &'a SearchParams,
    bx: ScaledBox,
    signal_std: f64,
    rkhs_norm: f64,
    std_floor: f64,
}

impl Context<'_> {
    fn probe(&self, zs: Vec<DVector<f64>>) -> Vec<MeritPoint> {
        let probes = self.gp.probe(&zs);
        zs.into_iter()
            .zip(probes)
            .map(|(z, p)| MeritPoint::new(z, p, self.params.exploration, self.std_floor))
            .collect()
    }

    /// Plans the next proposal of `a`, or marks it done.
    fn propose(&self, a: &mut Ascent) {
        let p = self.params;
        let g = self.bx.project(&a.at.z, &a.at.grad);
        let g_norm = g.norm();
        if g_norm <= p.gradient_tolerance {
            a.done = true;
            a.converged = true;
            return;
        }
        if a.iterations >= p.max_iterations || a.stretch < 1e-9 {
            a.done = true;
            return;
        }
        let e = &g / g_norm;
        let kappa = p.exploration;
        let mut reach = p.max_step;
        if kappa > 0.0 {
            reach = reach.min(a.at.std / (2.0 * self.signal_std));
        }
        let z_in = self.gp.scaled_inputs();
        let rhos: Vec<f64> = z_in.column_iter().map(|zj| (zj - &a.at.z).norm()).collect();
        let u_mean = mean_curvature_bound(
            self.gp.signal_var(),
            self.gp.alpha().as_slice(),
            &rhos,
            reach,
            self.rkhs_norm,
        );
        let u_std = if kappa > 0.0 {
            kappa * std_curvature_bound(self.signal_std, 0.5 * a.at.std.max(self.std_floor))
        } else {
            0.0
        };
        let u = (u_mean + u_std).max(1e-300);
        let travel = self.bx.max_travel(&a.at.z, &e);
        let t_safe = (g_norm / u).min(reach).min(travel);
        // Eq. (2)'s guaranteed gain along the step: ∫ (g − u t) dt.
        let promised = g_norm * t_safe - 0.5 * u * t_safe * t_safe;
        let t = (a.stretch * t_safe).min(travel);
        if t <= 0.0 {
            a.done = true;
            return;
        }
        let mut z = &a.at.z + &e * t;
        self.bx.clamp(&mut z);
        a.proposal = Some((z, promised));
    }
}

/// Climbs the merit μ + κσ (κ = `params.exploration`) from every start (input coordinates,
/// inside `bounds`) and returns the distinct maxima, best merit first, with statistics.
pub fn find_maxima(
    gp: &Gp,
    bounds: &Bounds,
    starts: &[Vec<f64>],
    params: &SearchParams,
) -> (Vec<Maximum>, SearchStats) {
    let alpha = gp.alpha();
    let rkhs_sq = alpha.dot(gp.rewards()) - gp.effective_noise_var() * alpha.norm_squared();
    let ctx = Context {
        gp,
        params,
        bx: ScaledBox::new(gp, bounds),
        signal_std: gp.signal_var().sqrt(),
        rkhs_norm: rkhs_sq.max(0.0).sqrt(),
        std_floor: 1e-12 * gp.signal_var().sqrt(),
    };
    let mut stats = SearchStats {
        starts: starts.len(),
        ..SearchStats::default()
    };
    let initial: Vec<DVector<f64>> = starts
        .iter()
        .map(|x| {
            let mut z = gp.scale(x);
            ctx.bx.clamp(&mut z);
            z
        })
        .collect();
    stats.evaluations += initial.len();
    let mut ascents: Vec<Ascent> = ctx
        .probe(initial)
        .into_iter()
        .map(|at| Ascent {
            at,
            stretch: 1.0,
            iterations: 0,
            done: false,
            converged: false,
            proposal: None,
        })
        .collect();

    loop {
        let mut active = Vec::new();
        for (i, a) in ascents.iter_mut().enumerate() {
            if a.done {
                continue;
            }
            ctx.propose(a);
            if a.proposal.is_some() {
                active.push(i);
            }
        }
        if active.is_empty() {
            break;
        }
        let zs: Vec<DVector<f64>> = active
            .iter()
            .map(|&i| {
                ascents[i]
                    .proposal
                    .as_ref()
                    .expect("active has a proposal")
                    .0
                    .clone()
            })
            .collect();
        stats.evaluations += zs.len();
        for (&i, candidate) in active.iter().zip(ctx.probe(zs)) {
            let a = &mut ascents[i];
            let (_, promised) = a.proposal.take().expect("active has a proposal");
            a.iterations += 1;
            let gain = candidate.merit - a.at.merit;
            let accept = if a.stretch > 1.0 {
                gain >= promised
            } else {
                gain >= 0.0
            };
            if accept {
                a.at = candidate;
                stats.steps += 1;
                a.stretch = (a.stretch.max(1.0) * 2.0).min(params.max_stretch);
            } else if a.stretch > 1.0 {
                a.stretch = 1.0;
            } else {
                a.stretch *= 0.5;
            }
        }
    }

    let found: Vec<Maximum> = ascents
        .into_iter()
        .map(|a| Maximum {
            x: gp.unscale(&a.at.z),
            mean: a.at.mean,
            std: a.at.std,
            merit: a.at.merit,
            converged: a.converged,
            starts: 1,
        })
        .collect();
    (merge(gp, found, params.merge_radius), stats)
}

/// Merges maxima closer than `radius` (in kernel widths), keeping the one with the best merit.
fn merge(gp: &Gp, mut found: Vec<Maximum>, radius: f64) -> Vec<Maximum> {
    found.sort_by(|a, b| b.merit.total_cmp(&a.merit));
    let mut kept: Vec<(DVector<f64>, Maximum)> = Vec::new();
    for m in found {
        let z = gp.scale(&m.x);
        match kept.iter_mut().find(|(zk, _)| (zk - &z).norm() <= radius) {
            Some((_, k)) => k.starts += m.starts,
            None => kept.push((z, m)),
        }
    }
    kept.into_iter().map(|(_, m)| m).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};

    fn random_gp(seed: u64, d: usize, n: usize) -> (Gp, Bounds, Vec<Vec<f64>>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let bounds = Bounds::new(vec![[0.0, 1.0]; d]).unwrap();
        let widths: Vec<f64> = (0..d).map(|_| rng.random_range(0.05..0.4)).collect();
        let xs: Vec<Vec<f64>> = (0..n)
            .map(|_| (0..d).map(|_| rng.random::<f64>()).collect())
            .collect();
        let mut gp = Gp::new(0.75, rng.random_range(0.02..0.3), widths);
        for x in &xs {
            gp.push(x, rng.random::<f64>());
        }
        (gp, bounds, xs)
    }

    /// Re-runs one ascent step by step and records the merit after every accepted step.
    fn merit_trace(gp: &Gp, bounds: &Bounds, start: &[f64], params: &SearchParams) -> Vec<f64> {
        let mut trace = Vec::new();
        let mut p = params.clone();
        for iters in 1..=40 {
            p.max_iterations = iters;
            let (m, _) = find_maxima(gp, bounds, &[start.to_vec()], &p);
            trace.push(m[0].merit);
        }
        trace
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 40, rng_seed: proptest::test_runner::RngSeed::Fixed(11), ..ProptestConfig::default() })]

        #[test]
        fn merit_never_decreases_along_an_ascent(seed in any::<u64>(), d in 1usize..4, n in 1usize..25) {
            let (gp, bounds, xs) = random_gp(seed, d, n);
            let params = SearchParams::default();
            let start = &xs[seed as usize % xs.len()];
            let (m0, _) = gp.predict(start);
            let s0 = gp.predict(start).1;
            let mut last = m0 + s0;
            for m in merit_trace(&gp, &bounds, start, &params) {
                prop_assert!(m >= last - 1e-12, "merit fell from {last} to {m}");
                last = m;
            }
        }

        #[test]
        fn plain_paper_steps_also_never_decrease_merit(seed in any::<u64>(), n in 1usize..15) {
            let (gp, bounds, xs) = random_gp(seed, 2, n);
            let params = SearchParams { max_stretch: 1.0, ..SearchParams::default() };
            let mut last = f64::NEG_INFINITY;
            for m in merit_trace(&gp, &bounds, &xs[0], &params) {
                prop_assert!(m >= last - 1e-12);
                last = m;
            }
        }

        #[test]
        fn converged_points_have_near_zero_projected_gradient(seed in any::<u64>(), d in 1usize..5, n in 1usize..30) {
            let (gp, bounds, xs) = random_gp(seed, d, n);
            let params = SearchParams::default();
            let (maxima, _) = find_maxima(&gp, &bounds, &xs, &params);
            prop_assert!(!maxima.is_empty());
            let bx = ScaledBox::new(&gp, &bounds);
            for m in maxima.iter().filter(|m| m.converged) {
                let z = gp.scale(&m.x);
                let p = gp.probe(std::slice::from_ref(&z)).pop().unwrap();
                let mp = MeritPoint::new(z.clone(), p, 1.0, 1e-12);
                let g = bx.project(&z, &mp.grad);
                prop_assert!(g.norm() <= 10.0 * params.gradient_tolerance, "gradient {}", g.norm());
            }
            // Most starts converge well within the iteration cap.
            let converged = maxima.iter().filter(|m| m.converged).count();
            prop_assert!(converged * 2 >= maxima.len());
        }

        #[test]
        fn maxima_are_distinct_and_sorted(seed in any::<u64>()) {
            let (gp, bounds, xs) = random_gp(seed, 2, 20);
            let params = SearchParams::default();
            let (maxima, stats) = find_maxima(&gp, &bounds, &xs, &params);
            prop_assert_eq!(maxima.iter().map(|m| m.starts).sum::<usize>(), stats.starts);
            for w in maxima.windows(2) {
                prop_assert!(w[0].merit >= w[1].merit);
            }
            for (i, a) in maxima.iter().enumerate() {
                for b in &maxima[i + 1..] {
                    let d = (gp.scale(&a.x) - gp.scale(&b.x)).norm();
                    prop_assert!(d > params.merge_radius);
                }
                prop_assert!(bounds.check_point("x", &a.x).is_ok());
            }
        }
    }

    #[test]
    fn finds_the_peak_of_a_single_bump() {
        let bounds = Bounds::new(vec![[0.0, 1.0]]).unwrap();
        let mut gp = Gp::new(0.75, 0.05, vec![0.1]);
        for i in 0..=20 {
            let x = i as f64 / 20.0;
            gp.push(&[x], (-((x - 0.63) / 0.1).powi(2)).exp());
        }
        let params = SearchParams {
            exploration: 0.0,
            ..SearchParams::default()
        };
        let (maxima, _) = find_maxima(&gp, &bounds, &[vec![0.5]], &params);
        assert!(maxima[0].converged);
        assert!((maxima[0].x[0] - 0.63).abs() < 0.01, "{:?}", maxima[0]);
    }
}
