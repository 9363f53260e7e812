//! The monotone mode search of Sections 2.3–2.5: every start climbs the merit μ + κσ.
//!
//! Each step moves along the projected merit gradient by `s = g / u` (Eq. 2), where u bounds
//! the merit's second derivative within the step's reach ([`super::step_bound`]), so the merit
//! cannot fall; steps are at most `max_step` long and stop at the action bounds. Because the
//! bound is loose where many kernel terms overlap, the search first tries a longer step along
//! the same direction — the secant (quasi-Newton) step from the change of the gradient over the
//! last move, or, before there is one, a step stretched by a doubling factor — at most
//! `max_stretch` times the guaranteed one. It keeps the longer step only when the merit gained
//! at least what the guaranteed step promises; otherwise it takes the guaranteed step. Every
//! accepted move therefore raises the merit, and a guaranteed step that rounding made worse is
//! halved rather than taken.
//!
//! A zero gradient does not make a maximum: a start placed exactly on a lone sample sits at a
//! minimum of σ, where the gradient vanishes by symmetry. When a start's gradient vanishes the
//! search probes the points `escape_probe` kernel widths away along each axis and moves to the
//! best of them if it has a higher merit (a few times at most), so that what it reports are
//! local maxima, not saddles or minima.
//!
//! All starts advance together: each round evaluates every active start's proposal in one
//! batch, which the GP computes as parallel matrix products. Starts that arrive in the same
//! `join_radius` cell as another start with a higher merit join it: from (nearly) the same
//! point they would follow (nearly) the same path, so each start still ends at a maximum its
//! ascent reaches, without the work being done twice.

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
    /// Stretch factor of a long step when there is no secant estimate (doubles while it pays).
    stretch: f64,
    /// The next proposal is the guaranteed step (after a long step failed).
    fallback: bool,
    /// Factor on the guaranteed step: 1, halved after a rounding failure.
    shrink: f64,
    iterations: usize,
    done: bool,
    converged: bool,
    /// Position and gradient before the last accepted move.
    previous: Option<(DVector<f64>, DVector<f64>)>,
    /// Probing moves left for escaping stationary points that are not maxima.
    escapes_left: usize,
    /// The pending proposal.
    proposal: Option<Proposal>,
    /// The start this one joined when they met.
    joined: Option<usize>,
}

/// What an ascent wants evaluated next.
enum Proposal {
    /// A step, with the merit gain the guaranteed step promises.
    Step {
        z: DVector<f64>,
        promised: f64,
        long: bool,
    },
    /// Probes around a stationary point.
    Escape { zs: Vec<DVector<f64>> },
}

impl Proposal {
    fn points(&self) -> Vec<DVector<f64>> {
        match self {
            Self::Step { z, .. } => vec![z.clone()],
            Self::Escape { zs } => zs.clone(),
        }
    }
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
            let zs = self.escape_probes(&a.at.z);
            // Only a start that never moved can sit on a minimum or saddle: an ascent that
            // climbed to a stationary point found a maximum in practice.
            if a.escapes_left == 0 || zs.is_empty() || a.previous.is_some() {
                a.done = true;
                a.converged = true;
            } else {
                a.proposal = Some(Proposal::Escape { zs });
            }
            return;
        }
        // A guaranteed step shrunk ten times failed to rounding: the merit is flat to machine
        // precision here.
        if a.iterations >= p.max_iterations || a.shrink < 1e-3 {
            a.done = true;
            return;
        }
        let kappa = p.exploration;
        let mut reach = p.max_step;
        if kappa > 0.0 {
            reach = reach.min(a.at.std / (2.0 * self.signal_std));
        }
        let z_in = self.gp.scaled_inputs();
        let rhos: Vec<f64> = z_in
            .column_iter()
            .map(|zj| {
                zj.iter()
                    .zip(a.at.z.iter())
                    .map(|(p, q)| (p - q) * (p - q))
                    .sum::<f64>()
                    .sqrt()
            })
            .collect();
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
        let e = &g / g_norm;
        let u = (u_mean + u_std).max(1e-300);
        let travel = self.bx.max_travel(&a.at.z, &e);
        let t_safe = (g_norm / u).min(reach).min(travel);
        // Eq. (2)'s guaranteed gain along the step: ∫ (g − u t) dt.
        let promised = g_norm * t_safe - 0.5 * u * t_safe * t_safe;
        let t = if a.fallback {
            a.shrink * t_safe
        } else {
            // The secant estimate of the curvature along the last move, when it is concave.
            let secant = a.previous.as_ref().and_then(|(z0, g0)| {
                let dz = &a.at.z - z0;
                let c = -(&a.at.grad - g0).dot(&dz) / dz.norm_squared();
                (c.is_finite() && c > 0.0).then(|| g_norm / c)
            });
            secant
                .unwrap_or(a.stretch * t_safe)
                .clamp(t_safe, p.max_stretch * t_safe)
                .min(travel)
        };
        let long = !a.fallback && t > t_safe * (1.0 + 1e-9);
        if t <= 0.0 {
            a.done = true;
            return;
        }
        let mut z = &a.at.z + &e * t;
        self.bx.clamp(&mut z);
        a.proposal = Some(Proposal::Step { z, promised, long });
    }

    /// The points `escape_probe` away from `z` along each axis, inside the box.
    fn escape_probes(&self, z: &DVector<f64>) -> Vec<DVector<f64>> {
        let h = self.params.escape_probe;
        let mut out = Vec::new();
        for i in 0..z.len() {
            for sign in [-1.0, 1.0] {
                let mut q = z.clone();
                q[i] += sign * h;
                self.bx.clamp(&mut q);
                if q[i] != z[i] {
                    out.push(q);
                }
            }
        }
        out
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
            stretch: 2.0,
            fallback: false,
            shrink: 1.0,
            iterations: 0,
            done: false,
            converged: false,
            previous: None,
            escapes_left: params.max_escapes,
            proposal: None,
            joined: None,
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
        let mut zs: Vec<DVector<f64>> = Vec::new();
        let mut spans = Vec::with_capacity(active.len());
        for &i in &active {
            let pts = ascents[i]
                .proposal
                .as_ref()
                .expect("active has a proposal")
                .points();
            spans.push((zs.len(), pts.len()));
            zs.extend(pts);
        }
        stats.evaluations += zs.len();
        let mut results: Vec<Option<MeritPoint>> = ctx.probe(zs).into_iter().map(Some).collect();
        for (&i, &(from, count)) in active.iter().zip(&spans) {
            let a = &mut ascents[i];
            let candidates = results[from..from + count]
                .iter_mut()
                .map(|c| c.take().expect("each result used once"));
            match a.proposal.take().expect("active has a proposal") {
                Proposal::Step { promised, long, .. } => {
                    let candidate = candidates.into_iter().next().expect("one point per step");
                    a.iterations += 1;
                    let gain = candidate.merit - a.at.merit;
                    let accept = if long { gain >= promised } else { gain >= 0.0 };
                    if accept {
                        let old = std::mem::replace(&mut a.at, candidate);
                        a.previous = Some((old.z, old.grad));
                        stats.steps += 1;
                        if long {
                            a.stretch = (a.stretch * 2.0).min(params.max_stretch);
                        }
                        a.fallback = false;
                        a.shrink = 1.0;
                    } else if long {
                        a.stretch = (a.stretch * 0.5).max(2.0);
                        a.fallback = true;
                    } else {
                        a.shrink *= 0.5;
                    }
                }
                Proposal::Escape { .. } => {
                    a.escapes_left -= 1;
                    let best = candidates.max_by(|p, q| p.merit.total_cmp(&q.merit));
                    match best {
                        Some(b) if b.merit > a.at.merit => {
                            a.at = b;
                            a.previous = None;
                            a.fallback = false;
                            stats.steps += 1;
                        }
                        _ => {
                            a.done = true;
                            a.converged = true;
                        }
                    }
                }
            }
        }
        join_met_starts(&mut ascents, params.join_radius);
    }

    let found: Vec<Maximum> = (0..ascents.len())
        .map(|i| {
            let mut k = i;
            while let Some(j) = ascents[k].joined {
                k = j;
            }
            let a = &ascents[k];
            // The box is kept in scaled coordinates; unscaling can step one rounding unit past
            // an end, so the reported point is clamped again in input coordinates.
            let mut x = gp.unscale(&a.at.z);
            bounds.clamp(&mut x);
            Maximum {
                x,
                mean: a.at.mean,
                std: a.at.std,
                merit: a.at.merit,
                converged: a.converged,
                starts: 1,
            }
        })
        .collect();
    (merge(gp, found, params.merge_radius), stats)
}

/// Lets every running start that shares a `radius` cell with a start of higher merit (ties: the
/// lower index) join it. The order makes joins acyclic.
fn join_met_starts(ascents: &mut [Ascent], radius: f64) {
    let cell =
        |z: &DVector<f64>| -> Vec<i64> { z.iter().map(|v| (v / radius).floor() as i64).collect() };
    let mut leader: std::collections::HashMap<Vec<i64>, usize> = std::collections::HashMap::new();
    for (i, a) in ascents.iter().enumerate() {
        if a.joined.is_some() {
            continue;
        }
        let better = |j: usize| {
            let b = &ascents[j];
            b.at.merit > a.at.merit || (b.at.merit == a.at.merit && j < i)
        };
        leader
            .entry(cell(&a.at.z))
            .and_modify(|j| {
                if !better(*j) {
                    *j = i;
                }
            })
            .or_insert(i);
    }
    for (i, a) in ascents.iter_mut().enumerate() {
        if a.done || a.joined.is_some() {
            continue;
        }
        if let Some(&j) = leader.get(&cell(&a.at.z))
            && j != i
        {
            a.joined = Some(j);
            a.done = true;
        }
    }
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
    fn a_lone_sample_is_not_reported_as_a_maximum() {
        // At a lone sample the merit gradient vanishes, but σ has a minimum there: the search
        // must leave it.
        let bounds = Bounds::new(vec![[0.0, 1.0]]).unwrap();
        let mut gp = Gp::new(0.75, 0.1, vec![0.1]);
        gp.push(&[0.5], 0.85);
        let (maxima, _) = find_maxima(&gp, &bounds, &[vec![0.5]], &SearchParams::default());
        assert!((maxima[0].x[0] - 0.5).abs() > 0.01, "{:?}", maxima[0]);
        let (m, s) = gp.predict(&[0.5]);
        assert!(maxima[0].merit > m + s);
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
