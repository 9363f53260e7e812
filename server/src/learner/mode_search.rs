//! The monotone mode search of Sections 2.3–2.5: every start climbs the merit μ + κσ.
//!
//! Each step moves along the projected merit gradient by `s = g / u` (Eq. 2), where u bounds
//! the merit's second derivative within the step's reach ([`super::step_bound`]), so the merit
//! cannot fall; steps are at most `max_step` long and stop at the action bounds. Because the
//! bound is loose where many kernel terms overlap, the search first tries a longer step along
//! the same direction — the secant (quasi-Newton) step from the change of the gradient over the
//! last move, or, before there is one, a step stretched by a doubling factor — at most
//! `max_stretch` times the guaranteed one. It keeps the longer step only when the merit gained
//! at least what the guaranteed step promises. A longer step that fails is retried once at the
//! peak of the quadratic through the point's slope and the failed step's merit (a line-search
//! backtrack, under the same promise); after that the search takes the guaranteed step. Every
//! accepted move therefore raises the merit, and a guaranteed step that rounding made worse is
//! halved rather than taken.
//!
//! A zero gradient does not make a maximum: a start placed exactly on a lone sample sits at a
//! minimum of σ, where the gradient vanishes by symmetry, and an ascent that keeps to a symmetry
//! axis climbs to a saddle. Wherever an ascent's projected gradient vanishes, the search computes
//! the merit's Hessian over the coordinates not held by a bound ([`Gp::curvature`]). Its largest
//! eigenvalue clearly negative confirms a maximum; otherwise the search probes both ways along
//! that eigenvector (far enough for the curvature to show above the gradient tolerance) and
//! moves to the better probe if it raises the merit, then climbs on (a few times at most). A
//! stationary point that no probe can leave is a (flat) maximum; one still not confirmed when
//! the escapes run out is reported unconverged. So `converged` means a confirmed local maximum.
//!
//! All starts advance together: each round evaluates every active start's proposal in one
//! batch, which the GP computes as parallel matrix products. Starts that arrive in the same
//! `join_radius` cell as another start with a higher merit join it, and so do starts that enter
//! a cell on another ascent's trail that the ascent passed at a merit at least their own: from
//! (nearly) the same point they would follow (nearly) the same path, so each start still ends
//! at a maximum its ascent reaches (with a merit at least its own), without the work being done
//! twice.

use super::bounds::Bounds;
use super::gp::{Curvature, Gp, Probe};
use super::params::SearchParams;
use super::step_bound::{mean_curvature_bound, std_curvature_bound};
use crate::numeric::{Exponential, simd};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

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
    /// Number of second-order tests (merit Hessians) at stationary points.
    pub curvatures: usize,
}

/// The merit and its gradient in scaled coordinates at one probed point.
#[derive(Debug, Clone)]
pub(crate) struct MeritPoint {
    pub z: DVector<f64>,
    pub mean: f64,
    pub std: f64,
    pub merit: f64,
    pub grad: DVector<f64>,
    /// ∂σ²/∂z, for the merit's Hessian where an ascent stops.
    pub grad_var: DVector<f64>,
    /// Squared distances to the stored inputs, for the step bound (empty when not computed).
    pub sq_dist: Vec<f64>,
}

impl MeritPoint {
    #[cfg(test)]
    fn new(z: DVector<f64>, p: Probe, kappa: f64, std_floor: f64) -> Self {
        Self::with_distances(z, p, Vec::new(), kappa, std_floor)
    }

    fn with_distances(
        z: DVector<f64>,
        p: Probe,
        sq_dist: Vec<f64>,
        kappa: f64,
        std_floor: f64,
    ) -> Self {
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
            grad_var: p.grad_var,
            sq_dist,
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
    /// The projected gradient vanished: the point waits for the second-order test.
    stationary: bool,
    /// The pending proposal.
    proposal: Option<Proposal>,
    /// The start this one joined when they met.
    joined: Option<usize>,
    /// Length of the next long step along the same direction: the peak of the quadratic
    /// through the last failed long step (at most one retry per point).
    retry: Option<f64>,
    /// The long step from this point has been retried.
    retried: bool,
}

impl Ascent {
    fn new(at: MeritPoint, params: &SearchParams) -> Self {
        Self {
            at,
            stretch: 2.0,
            fallback: false,
            shrink: 1.0,
            iterations: 0,
            done: false,
            converged: false,
            previous: None,
            escapes_left: params.max_escapes,
            stationary: false,
            proposal: None,
            joined: None,
            retry: None,
            retried: false,
        }
    }
}

/// What an ascent wants evaluated next.
enum Proposal {
    /// A step, with the merit gain the guaranteed step promises.
    Step {
        z: DVector<f64>,
        promised: f64,
        long: bool,
        /// Length of the step and the merit's slope along it, for the retry of a failed one.
        length: f64,
        slope: f64,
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

/// What a step proposal promised, for settling it once its merit is known.
#[derive(Debug, Clone, Copy)]
struct StepOutcome {
    promised: f64,
    long: bool,
    length: f64,
    slope: f64,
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

impl<'a> Context<'a> {
    fn new(gp: &'a Gp, bounds: &Bounds, params: &'a SearchParams) -> Self {
        let alpha = gp.alpha();
        let rkhs_sq = alpha.dot(gp.rewards()) - gp.effective_noise_var() * alpha.norm_squared();
        Self {
            gp,
            params,
            bx: ScaledBox::new(gp, bounds),
            signal_std: gp.signal_var().sqrt(),
            rkhs_norm: rkhs_sq.max(0.0).sqrt(),
            std_floor: 1e-12 * gp.signal_var().sqrt(),
        }
    }

    fn probe(&self, zs: Vec<DVector<f64>>) -> Vec<MeritPoint> {
        let probes = self.gp.probe_with_distances(&zs);
        zs.into_iter()
            .zip(probes)
            .map(|(z, (p, sq))| {
                MeritPoint::with_distances(z, p, sq, self.params.exploration, self.std_floor)
            })
            .collect()
    }

    /// [`Context::probe`] at the starts: those that are stored inputs (the paper's rule starts
    /// from every sample) in O(N d) each ([`Gp::probe_inputs`]), the others by the product.
    fn probe_starts(&self, zs: Vec<DVector<f64>>) -> Vec<MeritPoint> {
        let inputs = self.gp.scaled_inputs();
        let key = |z: &[f64]| z.iter().map(|v| v.to_bits()).collect::<Vec<u64>>();
        let mut stored: CellMap<Vec<u64>, usize> =
            CellMap::with_capacity_and_hasher(inputs.ncols(), Default::default());
        for j in 0..inputs.ncols() {
            // A repeated input keeps its first column (any of them gives the same k).
            stored.entry(key(inputs.column(j).as_slice())).or_insert(j);
        }
        let found: Vec<Option<usize>> = zs
            .iter()
            .map(|z| stored.get(&key(z.as_slice())).copied())
            .collect();
        let at_inputs: Vec<usize> = found.iter().flatten().copied().collect();
        let others: Vec<DVector<f64>> = zs
            .iter()
            .zip(&found)
            .filter(|(_, f)| f.is_none())
            .map(|(z, _)| z.clone())
            .collect();
        let mut at_inputs = self.gp.probe_inputs(&at_inputs).into_iter();
        let mut others = self.probe(others).into_iter();
        zs.into_iter()
            .zip(found)
            .map(|(z, f)| match f {
                Some(_) => {
                    let (p, sq) = at_inputs.next().expect("one probe per stored start");
                    MeritPoint::with_distances(z, p, sq, self.params.exploration, self.std_floor)
                }
                None => others.next().expect("one probe per other start"),
            })
            .collect()
    }

    /// Plans the next proposal of `a`, or marks it done; `E` evaluates the step bound's
    /// exponentials.
    #[inline(always)]
    fn propose<E: Exponential>(&self, a: &mut Ascent) {
        let p = self.params;
        let g = self.bx.project(&a.at.z, &a.at.grad);
        let g_norm = g.norm();
        if g_norm <= p.gradient_tolerance {
            // A vanishing gradient makes a stationary point, not a maximum: an ascent can climb
            // to a saddle (along a symmetry axis, say) as well as a start can sit on one. The
            // second-order test in `confirm` decides.
            a.stationary = true;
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
        if a.at.sq_dist.len() != self.gp.len() {
            a.at.sq_dist = self.gp.squared_distances_to(&a.at.z);
        }
        let u_mean = mean_curvature_bound::<E>(
            self.gp.signal_var(),
            self.gp.alpha().as_slice(),
            &a.at.sq_dist,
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
        let t = if let Some(retry) = a.retry.take() {
            retry.clamp(t_safe, p.max_stretch * t_safe).min(travel)
        } else if a.fallback {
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
        a.proposal = Some(Proposal::Step {
            z,
            promised,
            long,
            length: t,
            slope: g_norm,
        });
    }

    /// The second-order test at a stationary point of `a`, given the curvature of μ and σ²
    /// there: confirms a maximum (done, converged) or proposes the two probes along the
    /// direction of largest curvature of the merit, restricted to the coordinates not held by a
    /// bound. The merit's Hessian is `∂²μ + κ (∂²σ²/(2σ) − ∂σ² ∂σ²ᵀ/(4σ³))`.
    fn confirm(&self, a: &mut Ascent, c: &Curvature) {
        a.stationary = false;
        let p = self.params;
        let z = &a.at.z;
        let free: Vec<usize> = (0..z.len())
            .filter(|&i| z[i] > self.bx.lo[i] && z[i] < self.bx.hi[i])
            .collect();
        if free.is_empty() {
            // A corner with the gradient pointing out of the box: a maximum (KKT).
            a.done = true;
            a.converged = true;
            return;
        }
        let kappa = p.exploration;
        let s = a.at.std.max(self.std_floor);
        let gv = &a.at.grad_var;
        let h = DMatrix::from_fn(free.len(), free.len(), |r, q| {
            let (i, j) = (free[r], free[q]);
            c.hess_mean[(i, j)]
                + kappa * (c.hess_var[(i, j)] / (2.0 * s) - gv[i] * gv[j] / (4.0 * s * s * s))
        });
        // A Hessian that is not finite (σ at its floor) cannot confirm anything.
        let Some(eig) = nalgebra::SymmetricEigen::try_new(h, f64::EPSILON, 1000) else {
            a.done = true;
            return;
        };
        let (top, lambda) = eig
            .eigenvalues
            .iter()
            .copied()
            .enumerate()
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .expect("at least one free coordinate");
        if lambda < -CURVATURE_MARGIN {
            a.done = true;
            a.converged = true;
            return;
        }
        if a.escapes_left == 0 {
            // Still not a maximum after every escape allowed: report it as unconverged.
            a.done = true;
            return;
        }
        // Far enough that the curvature's gain ½λh² beats what a gradient below the tolerance
        // could lose, 10 times over; at least `escape_probe`, at most one step.
        let reach = if lambda > 0.0 {
            (20.0 * p.gradient_tolerance / lambda)
                .min(p.max_step)
                .max(p.escape_probe)
        } else {
            p.escape_probe
        };
        let e = eig.eigenvectors.column(top);
        let mut zs = Vec::with_capacity(2);
        for sign in [-1.0, 1.0] {
            let mut q = z.clone();
            for (r, &i) in free.iter().enumerate() {
                q[i] += sign * reach * e[r];
            }
            self.bx.clamp(&mut q);
            if q != *z {
                zs.push(q);
            }
        }
        if zs.is_empty() {
            a.done = true;
            a.converged = true;
        } else {
            a.proposal = Some(Proposal::Escape { zs });
        }
    }

    /// Takes or refuses the evaluated step of `a` (Eq. 2's guarantee, or the longer step's
    /// promise) and sets up the next proposal's length.
    fn settle_step(&self, a: &mut Ascent, candidate: MeritPoint, step: &StepOutcome) -> bool {
        let StepOutcome {
            promised,
            long,
            length,
            slope,
        } = *step;
        a.iterations += 1;
        let gain = candidate.merit - a.at.merit;
        let accept = if long { gain >= promised } else { gain >= 0.0 };
        if accept {
            let old = std::mem::replace(&mut a.at, candidate);
            a.previous = Some((old.z, old.grad));
            if long {
                a.stretch = (a.stretch * 2.0).min(self.params.max_stretch);
            }
            a.fallback = false;
            a.shrink = 1.0;
            a.retried = false;
        } else if long {
            a.stretch = (a.stretch * 0.5).max(2.0);
            // The slope at the point and the merit at the failed length fix a quadratic along
            // the direction; a step to its peak (at most half the failed length) is tried once
            // before the guaranteed step, under the same promise. A secant step that overshoots
            // a narrow ridge otherwise falls back to the guaranteed step, which the loose bound
            // makes tens of times shorter than the ridge's own scale.
            let c = 2.0 * (slope * length - gain) / (length * length);
            let retry = slope / c;
            if !a.retried && c > 0.0 && retry.is_finite() {
                a.retry = Some(retry.min(0.5 * length));
                a.retried = true;
            } else {
                a.fallback = true;
            }
        } else {
            // A guaranteed step (or one cut short by a bound) that rounding made worse: the
            // next proposal is the guaranteed step at half the length, and so on.
            a.fallback = true;
            a.shrink *= 0.5;
        }
        accept
    }
}

/// Smallest curvature magnitude, in merit per squared kernel width, that a negative Hessian
/// eigenvalue must have to confirm a maximum without probing: below it the merit is flat enough
/// along that direction that the probes decide.
const CURVATURE_MARGIN: f64 = 1e-6;

/// Climbs the merit μ + κσ (κ = `params.exploration`) from every start (input coordinates,
/// inside `bounds`) and returns the distinct maxima, best merit first, with statistics.
pub fn find_maxima(
    gp: &Gp,
    bounds: &Bounds,
    starts: &[Vec<f64>],
    params: &SearchParams,
) -> (Vec<Maximum>, SearchStats) {
    // On one of rayon's threads: each round's parallel probes and proposals are then split
    // within the pool (this thread takes part, the other steals), instead of being handed from
    // outside it to a woken worker and back, twice a round. The split, and so every result, is
    // the same either way.
    rayon::scope(|_| search(gp, bounds, starts, params))
}

fn search(
    gp: &Gp,
    bounds: &Bounds,
    starts: &[Vec<f64>],
    params: &SearchParams,
) -> (Vec<Maximum>, SearchStats) {
    let ctx = Context::new(gp, bounds, params);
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
        .probe_starts(initial)
        .into_iter()
        .map(|at| Ascent::new(at, params))
        .collect();

    let mut meetings = Meetings::new(params.join_radius, ascents.len());
    // Starts that already share a cell meet before their first step, as after any other.
    meetings.meet(&mut ascents);
    loop {
        let mut active = Vec::new();
        let mut stationary = Vec::new();
        // Each start's proposal (its step bound sums over the stored inputs) depends on that
        // start alone: a round with enough of them plans them on every thread.
        let running = ascents.iter().filter(|a| !a.done).count();
        if running > 1 && running * gp.len() >= PARALLEL_WORK {
            ascents
                .par_iter_mut()
                .with_min_len(PARALLEL_MIN_STARTS)
                .for_each(|a| {
                    simd::vectorized_with_exponential(Proposals {
                        ctx: &ctx,
                        ascents: std::slice::from_mut(a),
                    })
                });
        } else {
            simd::vectorized_with_exponential(Proposals {
                ctx: &ctx,
                ascents: &mut ascents,
            });
        }
        for (i, a) in ascents.iter().enumerate() {
            if a.done {
                continue;
            }
            if a.stationary {
                stationary.push(i);
            } else if a.proposal.is_some() {
                active.push(i);
            }
        }
        if !stationary.is_empty() {
            let zs: Vec<DVector<f64>> = stationary
                .iter()
                .map(|&i| ascents[i].at.z.clone())
                .collect();
            stats.curvatures += zs.len();
            for (&i, c) in stationary.iter().zip(gp.curvature(&zs)) {
                ctx.confirm(&mut ascents[i], &c);
                if ascents[i].proposal.is_some() {
                    active.push(i);
                }
            }
            active.sort_unstable();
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
                Proposal::Step {
                    promised,
                    long,
                    length,
                    slope,
                    ..
                } => {
                    let candidate = candidates.into_iter().next().expect("one point per step");
                    let step = StepOutcome {
                        promised,
                        long,
                        length,
                        slope,
                    };
                    if ctx.settle_step(a, candidate, &step) {
                        stats.steps += 1;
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
                            a.shrink = 1.0;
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
        meetings.meet(&mut ascents);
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

/// Running starts × stored inputs from which a round's proposals are planned on every thread:
/// a step bound's term is a few nanoseconds, so below about 10 µs of terms handing half of them
/// to the other thread costs more than it saves. (With the probes split from 1000,
/// [`Gp::probe_with_distances`], 6-D N = 100 asks were 7 % faster at 5000 than at 20 000 and the
/// same at 2000 as at 5000; an earlier measurement, with the probes split from 2000, had found
/// 2000 4–6 % slower than 20 000.)
const PARALLEL_WORK: usize = 5000;
/// The fewest starts one thread plans in a parallel round.
const PARALLEL_MIN_STARTS: usize = 4;

/// Plans the next proposal of every running start, compiled for AVX2 where the CPU has it, with
/// the fused exponential where it also has FMA (the step bound's sum over the stored inputs is
/// most of the work).
struct Proposals<'c, 'a> {
    ctx: &'c Context<'a>,
    ascents: &'c mut [Ascent],
}

impl simd::WithExponential for Proposals<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn run<E: Exponential>(self) {
        for a in self.ascents.iter_mut() {
            if !a.done {
                self.ctx.propose::<E>(a);
            }
        }
    }
}

/// Where ascents meet, round after round: starts that share a cell ([`join_met_starts`]) and
/// trails ([`Trails`]). An ascent that is done and has not joined another never moves again, so
/// once a round's meetings have seen it, its cell is kept (in `leaders`, and on the trails)
/// instead of being computed and hashed again in every later round: the same joins as looking
/// at every ascent each round, for the running ones only (late rounds have a few of them among
/// hundreds of settled ones).
struct Meetings {
    radius: f64,
    trails: Trails,
    /// Per ascent: done, not joined, and seen by a round's meetings.
    settled: Vec<bool>,
    /// For every cell that holds settled ascents, the best of them (by merit, then the lower
    /// index).
    leaders: CellMap<Box<[i64]>, usize>,
}

impl Meetings {
    fn new(radius: f64, ascents: usize) -> Self {
        Self {
            radius,
            trails: Trails::new(),
            settled: vec![false; ascents],
            leaders: CellMap::default(),
        }
    }

    /// The round's joins: starts that meet, then trails; then the ascents that are now done
    /// for good are settled.
    fn meet(&mut self, ascents: &mut [Ascent]) {
        let fresh: Vec<usize> = (0..ascents.len())
            .filter(|&i| ascents[i].joined.is_none() && !self.settled[i])
            .collect();
        let cells = Cells::of(ascents, fresh, self.radius);
        join_met_starts(ascents, &cells, &mut self.leaders);
        self.trails.join_and_record(ascents, &cells);
        for (settled, a) in self.settled.iter_mut().zip(ascents.iter()) {
            *settled |= a.done && a.joined.is_none();
        }
    }
}

/// The grid cells of some ascents (in index order), computed once a round for both kinds of
/// meeting.
struct Cells {
    ascents: Vec<usize>,
    d: usize,
    coords: Vec<i64>,
}

impl Cells {
    fn of(ascents: &[Ascent], which: Vec<usize>, radius: f64) -> Self {
        let d = ascents.first().map_or(0, |a| a.at.z.len());
        let coords = which
            .iter()
            .flat_map(|&i| ascents[i].at.z.iter().map(|v| floor_to_i64(v / radius)))
            .collect();
        Self {
            ascents: which,
            d,
            coords,
        }
    }

    /// The `f`-th ascent's cell.
    fn cell(&self, f: usize) -> &[i64] {
        &self.coords[f * self.d..(f + 1) * self.d]
    }
}

/// `x.floor() as i64`, without the call to libm's `floor` that a baseline x86-64 build makes
/// (SSE2 has no rounding instruction): the truncation, one less where it rounded up. The same
/// value for every `x`, saturating at the ends of `i64` and 0 for NaN as the cast does.
fn floor_to_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// Lets every running start that shares a cell with a start of higher merit (ties: the lower
/// index) join it. The order makes joins acyclic. `cells` holds the unsettled starts; the
/// settled ones (done and not joined in an earlier round) are leaders through `leaders`, the
/// best of them per cell, which the starts done since join here.
fn join_met_starts(
    ascents: &mut [Ascent],
    cells: &Cells,
    leaders: &mut CellMap<Box<[i64]>, usize>,
) {
    // Whether start j is better than start i.
    let better = |j: usize, i: usize| {
        let (a, b) = (&ascents[i], &ascents[j]);
        b.at.merit > a.at.merit || (b.at.merit == a.at.merit && j < i)
    };
    let fresh = &cells.ascents;
    let mut leader: CellMap<&[i64], usize> =
        CellMap::with_capacity_and_hasher(fresh.len(), Default::default());
    for (f, &i) in fresh.iter().enumerate() {
        leader
            .entry(cells.cell(f))
            .and_modify(|j| {
                if !better(*j, i) {
                    *j = i;
                }
            })
            .or_insert(i);
    }
    let joins: Vec<(usize, usize)> = fresh
        .iter()
        .enumerate()
        .filter(|&(_, &i)| !ascents[i].done)
        .filter_map(|(f, &i)| {
            let mut j = leader[cells.cell(f)];
            if let Some(&s) = leaders.get(cells.cell(f))
                && better(s, j)
            {
                j = s;
            }
            (j != i).then_some((i, j))
        })
        .collect();
    for (f, &i) in fresh.iter().enumerate() {
        if !ascents[i].done {
            continue;
        }
        match leaders.get_mut(cells.cell(f)) {
            Some(j) => {
                if better(i, *j) {
                    *j = i;
                }
            }
            None => {
                leaders.insert(cells.cell(f).into(), i);
            }
        }
    }
    for (i, j) in joins {
        ascents[i].joined = Some(j);
        ascents[i].done = true;
    }
}

/// A map keyed by grid cells, with a fast fixed hasher (SipHash's rounds were 2–4 % of a
/// search; the keys are ours, not an attacker's).
type CellMap<K, V> = std::collections::HashMap<K, V, foldhash::fast::FixedState>;

/// The cells every ascent has visited, with the best merit it had there: a start that enters a
/// cell another ascent passed through at a merit at least its own joins that ascent.
struct Trails {
    cells: CellMap<Box<[i64]>, (usize, f64)>,
}

impl Trails {
    fn new() -> Self {
        Self {
            cells: CellMap::default(),
        }
    }

    /// Joins the running ascents of `cells` that entered a trail where it was at least as
    /// high, and records where the others are (those that joined a start this round are
    /// skipped; settled ascents are not in `cells`: recorded when they were done, they have not
    /// moved since).
    fn join_and_record(&mut self, ascents: &mut [Ascent], cells: &Cells) {
        let root = |ascents: &[Ascent], mut k: usize| {
            while let Some(j) = ascents[k].joined {
                k = j;
            }
            k
        };
        for (f, &i) in cells.ascents.iter().enumerate() {
            if ascents[i].joined.is_some() {
                continue;
            }
            let key = cells.cell(f);
            let merit = ascents[i].at.merit;
            if !ascents[i].done
                && let Some(&(j, m)) = self.cells.get(key)
                && m >= merit
            {
                let r = root(ascents, j);
                if r != i {
                    ascents[i].joined = Some(r);
                    ascents[i].done = true;
                    continue;
                }
            }
            match self.cells.get_mut(key) {
                Some(e) => {
                    if merit > e.1 {
                        *e = (i, merit);
                    }
                }
                None => {
                    self.cells.insert(key.into(), (i, merit));
                }
            }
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

/// Most times [`resume_unconverged_leader`] continues an ascent that hit the iteration cap.
pub const MAX_RESUMES: usize = 3;

/// While the best of `maxima` (best first, as [`find_maxima`] returns them) stopped at the
/// iteration cap, climbs on from it with a fresh budget (at most [`MAX_RESUMES`] times), so that
/// the answer's leader is a confirmed maximum whenever the search can reach one. The statistics
/// add up every resumed ascent.
pub fn resume_unconverged_leader(
    gp: &Gp,
    bounds: &Bounds,
    mut maxima: Vec<Maximum>,
    params: &SearchParams,
    stats: &mut SearchStats,
) -> Vec<Maximum> {
    for _ in 0..MAX_RESUMES {
        match maxima.first() {
            Some(m) if !m.converged => {}
            _ => break,
        }
        let leader = maxima.remove(0);
        let (mut again, more) = find_maxima(gp, bounds, std::slice::from_ref(&leader.x), params);
        stats.steps += more.steps;
        stats.evaluations += more.evaluations;
        stats.curvatures += more.curvatures;
        let mut m = again.remove(0);
        m.starts = leader.starts;
        maxima.push(m);
        maxima = merge(gp, maxima, params.merge_radius);
    }
    maxima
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

    /// The merit's Hessian (κ = 1) at an input point, in scaled coordinates.
    fn merit_hessian(gp: &Gp, x: &[f64]) -> DMatrix<f64> {
        let z = gp.scale(x);
        let p = gp.probe(std::slice::from_ref(&z)).pop().unwrap();
        let c = gp.curvature(std::slice::from_ref(&z)).pop().unwrap();
        let s = p.std();
        let g = &p.grad_var;
        &c.hess_mean + &c.hess_var / (2.0 * s) - g * g.transpose() / (4.0 * s * s * s)
    }

    /// Eigenvalues of [`merit_hessian`], ascending.
    fn merit_hessian_eigenvalues(gp: &Gp, x: &[f64]) -> Vec<f64> {
        let h = merit_hessian(gp, x);
        let mut e: Vec<f64> = h.symmetric_eigenvalues().iter().copied().collect();
        e.sort_by(f64::total_cmp);
        e
    }

    fn gp_2d(samples: &[([f64; 2], f64)]) -> Gp {
        Gp::with_data(
            0.75,
            0.1,
            vec![1.0, 1.0],
            samples.iter().map(|(x, r)| (x.as_slice(), *r)),
        )
    }

    #[test]
    fn an_ascent_that_climbs_to_a_saddle_is_tested_and_climbs_on() {
        // Issue 13: the start at (0, 0) climbs the symmetry axis to the saddle (2.090, 0)
        // (merit 1.190), which was reported as a converged maximum; the maxima are at
        // (1.987, ±0.963) with merit 1.278.
        let gp = gp_2d(&[([0.0, 0.0], 0.3), ([2.2, 1.7], 1.0), ([2.2, -1.7], 1.0)]);
        let bounds = Bounds::new(vec![[-5.0, 5.0]; 2]).unwrap();
        let saddle = merit_hessian_eigenvalues(&gp, &[2.090, 0.0]);
        assert!(saddle[0] < 0.0 && saddle[1] > 0.0, "{saddle:?}");
        let (maxima, _) = find_maxima(&gp, &bounds, &[vec![0.0, 0.0]], &SearchParams::default());
        let m = &maxima[0];
        assert!(m.converged, "{m:?}");
        assert!(
            (m.x[0] - 1.987).abs() < 0.005 && (m.x[1].abs() - 0.963).abs() < 0.005,
            "{m:?}"
        );
        assert!((m.merit - 1.278).abs() < 0.001, "{m:?}");
        assert!(merit_hessian_eigenvalues(&gp, &m.x)[1] < 0.0);
    }

    #[test]
    fn a_stationary_point_is_tested_along_its_hessian_not_only_the_axes() {
        // Issue 13: high rewards on the diagonal, none on the anti-diagonal. The origin is a
        // saddle whose curvature along both axes is negative, so probes along the axes
        // "confirmed" it as a maximum.
        let gp = gp_2d(&[
            ([0.0, 0.0], 0.9),
            ([0.6, 0.6], 1.0),
            ([-0.6, -0.6], 1.0),
            ([0.6, -0.6], 0.0),
            ([-0.6, 0.6], 0.0),
        ]);
        let bounds = Bounds::new(vec![[-3.0, 3.0]; 2]).unwrap();
        let origin = merit_hessian_eigenvalues(&gp, &[0.0, 0.0]);
        assert!(
            (origin[0] + 2.74).abs() < 0.01 && (origin[1] - 0.84).abs() < 0.01,
            "{origin:?}"
        );
        let h = merit_hessian(&gp, &[0.0, 0.0]);
        assert!(h[(0, 0)] < 0.0 && h[(1, 1)] < 0.0, "{h}");
        let (maxima, _) = find_maxima(&gp, &bounds, &[vec![0.0, 0.0]], &SearchParams::default());
        let m = &maxima[0];
        let (mu, sd) = gp.predict(&[0.0, 0.0]);
        assert!(m.converged, "{m:?}");
        assert!(m.x[0].hypot(m.x[1]) > 0.05, "{m:?}");
        assert!(m.merit > mu + sd + 1e-6, "{m:?}");
        assert!(merit_hessian_eigenvalues(&gp, &m.x)[1] < 0.0);
    }

    #[test]
    fn a_failed_guaranteed_step_is_retried_at_half_the_length() {
        // Issue 13: a step that was not a stretched one (with max_stretch = 1, or cut short by a
        // bound) only halved a factor that was read in the fallback state, so the same step was
        // proposed ten times. Fail each kind once by hand and check the next proposal.
        let gp = gp_2d(&[([0.0, 0.0], 0.3), ([0.8, 0.3], 0.9)]);
        let bounds = Bounds::new(vec![[-2.0, 2.0], [-2.0, 2.0]]).unwrap();
        let plain = SearchParams {
            max_stretch: 1.0,
            ..SearchParams::default()
        };
        let stretched = SearchParams::default();
        // Next to the upper end of x, the step towards (0.8, 0.3) is cut short by the bound.
        let near_bound = Bounds::new(vec![[-2.0, 0.01], [-2.0, 2.0]]).unwrap();
        for (params, bounds, start) in [
            (&plain, &bounds, [0.0, 0.0]),
            (&stretched, &near_bound, [0.0, 0.0]),
        ] {
            let ctx = Context::new(&gp, bounds, params);
            let z0 = gp.scale(&start);
            let mut a = Ascent::new(ctx.probe(vec![z0]).pop().unwrap(), params);
            let mut lengths = Vec::new();
            for _ in 0..3 {
                ctx.propose::<crate::numeric::Plain>(&mut a);
                let Some(Proposal::Step {
                    z,
                    promised,
                    long,
                    length,
                    slope,
                }) = a.proposal.take()
                else {
                    panic!("expected a step");
                };
                assert!(!long);
                lengths.push((&z - &a.at.z).norm());
                let mut worse = a.at.clone();
                worse.merit -= 1.0;
                let step = StepOutcome {
                    promised,
                    long,
                    length,
                    slope,
                };
                assert!(!ctx.settle_step(&mut a, worse, &step));
            }
            assert!(lengths[0] > 0.0);
            for w in lengths.windows(2) {
                assert!((w[1] - 0.5 * w[0]).abs() <= 1e-12 * w[0], "{lengths:?}");
            }
        }
    }

    /// One round of trail joins over every ascent that has not joined another.
    fn record(trails: &mut Trails, ascents: &mut [Ascent], radius: f64) {
        let which: Vec<usize> = (0..ascents.len())
            .filter(|&i| ascents[i].joined.is_none())
            .collect();
        let cells = Cells::of(ascents, which, radius);
        trails.join_and_record(ascents, &cells);
    }

    #[test]
    fn the_cell_floor_is_the_floor() {
        for x in [
            -2.5,
            -2.0,
            -1e-300,
            -0.0,
            0.0,
            1e-300,
            0.3,
            2.0,
            2.5,
            1e17,
            -1e17,
            1e300,
            -1e300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            assert_eq!(floor_to_i64(x), x.floor() as i64, "{x}");
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..100_000 {
            let x = rng.random_range(-1e3..1e3) / 0.3;
            assert_eq!(floor_to_i64(x), x.floor() as i64, "{x}");
        }
    }

    #[test]
    fn a_start_joins_a_trail_only_where_the_trail_was_at_least_as_high() {
        let gp = gp_2d(&[([0.0, 0.0], 0.3), ([0.8, 0.3], 0.9)]);
        let bounds = Bounds::new(vec![[-2.0, 2.0]; 2]).unwrap();
        let params = SearchParams::default();
        let ctx = Context::new(&gp, &bounds, &params);
        let at = |x: [f64; 2]| ctx.probe(vec![gp.scale(&x)]).pop().unwrap();
        let mut ascents = vec![
            Ascent::new(at([0.5, 0.2]), &params),
            Ascent::new(at([-1.5, 1.5]), &params),
        ];
        let mut trails = Trails::new();
        record(&mut trails, &mut ascents, params.join_radius);
        assert!(ascents.iter().all(|a| a.joined.is_none()));
        // The first ascent moves on; the second arrives where the first was, at a lower merit.
        ascents[0].at = at([0.7, 0.3]);
        let mut lower = at([0.5, 0.2]);
        lower.merit -= 1e-3;
        ascents[1].at = lower;
        record(&mut trails, &mut ascents, params.join_radius);
        assert_eq!(ascents[1].joined, Some(0));
        assert!(ascents[1].done && ascents[0].joined.is_none());
        // A start that is higher than the trail was there does not join it.
        let mut again = vec![
            Ascent::new(at([0.5, 0.2]), &params),
            Ascent::new(at([-1.5, 1.5]), &params),
        ];
        let mut trails = Trails::new();
        record(&mut trails, &mut again, params.join_radius);
        again[0].at = at([0.7, 0.3]);
        let mut higher = at([0.5, 0.2]);
        higher.merit += 1e-3;
        again[1].at = higher;
        record(&mut trails, &mut again, params.join_radius);
        assert!(again[1].joined.is_none() && !again[1].done);
    }

    #[test]
    fn starts_that_share_a_cell_meet_before_their_first_step() {
        // Two samples 0.1 kernel widths apart on the slope of a bump: one cell of 0.3 widths.
        let bounds = Bounds::new(vec![[0.0, 1.0]]).unwrap();
        let mut gp = Gp::new(0.75, 0.1, vec![0.1]);
        for (x, r) in [(0.34, 0.2), (0.35, 0.25), (0.6, 0.9)] {
            gp.push(&[x], r);
        }
        let params = SearchParams::default();
        let (x0, x1) = ([0.34], [0.35]);
        let cell = |x: &[f64; 1]| (gp.scale(x)[0] / params.join_radius).floor();
        assert_eq!(cell(&x0), cell(&x1));
        let higher = if gp.predict(&x1).0 > gp.predict(&x0).0 {
            x1
        } else {
            x0
        };
        let (alone, alone_stats) = find_maxima(&gp, &bounds, &[higher.to_vec()], &params);
        let (both, both_stats) = find_maxima(&gp, &bounds, &[x0.to_vec(), x1.to_vec()], &params);
        // The lower start costs its own probe and nothing more, and reports the higher's maximum.
        assert_eq!(both_stats.evaluations, alone_stats.evaluations + 1);
        assert_eq!(both_stats.steps, alone_stats.steps);
        assert_eq!(both.len(), 1);
        assert_eq!(both[0].starts, 2);
        assert_eq!(both[0].x, alone[0].x);
    }

    #[test]
    fn a_search_finds_the_same_maxima_bit_for_bit_on_one_thread_and_on_two() {
        // Large enough that the probes and the proposals run in parallel, split by threads.
        let (gp, bounds, xs) = random_gp(8, 6, 300);
        let params = SearchParams::default();
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| find_maxima(&gp, &bounds, &xs, &params))
        };
        let (one, one_stats) = on(1);
        let (two, two_stats) = on(2);
        assert!(one.len() > 1, "{} maxima", one.len());
        assert_eq!(one, two);
        assert_eq!(one_stats, two_stats);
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
