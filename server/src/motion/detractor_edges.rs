//! The ECVDs of one plan laid out for the detractor sums of Sec. 3.3: the target's edges, then the
//! clutter's, their coordinates four neighbouring edges side by side, summed branch-free in four
//! partial sums with an inlined exponential, and a group of four skipped when all its weights lie
//! past the cut-off. The fields are those of [`detractor`](super::detractor)'s reference sums:
//! the same terms, the same cut-off, only rounding differs (see `server/docs/motion.md`).

use std::ops::Range;

use nalgebra::{Matrix3, Point3, Vector3};

use super::detractor::{DetractorParams, LOG_WEIGHT_CUTOFF};
use crate::numeric::{Exponential, simd};
use crate::perception::Ecvd;

/// Which of a plan's edges a field reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeGroup {
    /// The target's (and the table's) and the clutter's.
    Every,
    /// The target's and the table's.
    Target,
    /// The clutter's ("ECVDs pertaining to the scene rather than the object").
    Clutter,
}

/// The signed gains of the fingers' field per edge group: positive opens, negative closes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FingerGains {
    /// Gain of each target (and table) edge's term.
    pub target: f64,
    /// Gain of each clutter edge's term.
    pub clutter: f64,
}

impl FingerGains {
    /// One gain per edge of `edges.ecvds(EdgeGroup::Every)`, in its order: the reference sum's
    /// `gains`.
    pub fn per_edge(&self, edges: &DetractorEdges) -> Vec<f64> {
        let mut gains = vec![self.target; edges.targets];
        gains.resize(edges.ecvds.len(), self.clutter);
        gains
    }
}

/// Edges per lane group: the sums run over four edges at a time, each in its own partial sum, so
/// that the terms of one group are independent work the compiler can put side by side.
const LANES: usize = 4;

/// Where padding edges lie, m from the origin on every axis: beyond any hand (their weights are
/// e^(−h · 3e12) relative to any edge within 1000 km of the hand, so they count as zero, exactly).
const PADDING: f64 = 1e6;

/// Four edges' coordinates side by side, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct EdgeLanes {
    position: [[f64; LANES]; 3],
    direction: [[f64; LANES]; 3],
}

impl EdgeLanes {
    /// Up to four edges; padding fills the rest.
    fn of(edges: &[Ecvd]) -> Self {
        let mut lanes = Self {
            position: [[PADDING; LANES]; 3],
            direction: [[1.0, 1.0, 1.0, 1.0], [0.0; LANES], [0.0; LANES]],
        };
        for (j, e) in edges.iter().enumerate() {
            let (p, d) = (e.position(), e.direction());
            for axis in 0..3 {
                lanes.position[axis][j] = p[axis];
                lanes.direction[axis][j] = d[axis];
            }
        }
        lanes
    }
}

/// A plan's ECVDs, the target's first and the clutter's after them, each group in its given order
/// (and, for the sums, packed four by four in the order of their cells).
#[derive(Debug, Clone)]
pub struct DetractorEdges {
    ecvds: Vec<Ecvd>,
    targets: usize,
    /// The target's lane groups, then the clutter's (each group's last one padded).
    lanes: Vec<EdgeLanes>,
    target_lanes: usize,
}

/// The log-weights a field's first pass keeps for its second: one per thread that sums fields
/// of the same [`DetractorEdges`] at once.
#[derive(Debug, Clone, Default)]
pub struct FieldScratch {
    log_weights: Vec<[f64; LANES]>,
}

impl DetractorEdges {
    /// Lays out `ecvds_in_world`; `clutter[i]` says whether the i-th is clutter, and ECVDs beyond
    /// the end of `clutter` are the target's.
    pub fn new(ecvds_in_world: &[Ecvd], clutter: &[bool]) -> Self {
        let is_clutter = |i: usize| clutter.get(i).copied().unwrap_or(false);
        let group = |want_clutter: bool| {
            ecvds_in_world
                .iter()
                .enumerate()
                .filter(move |(i, _)| is_clutter(*i) == want_clutter)
                .map(|(_, e)| *e)
        };
        let mut ecvds: Vec<Ecvd> = group(false).collect();
        let targets = ecvds.len();
        ecvds.extend(group(true));
        let mut lanes = lanes_of(&ecvds[..targets]);
        let target_lanes = lanes.len();
        lanes.extend(lanes_of(&ecvds[targets..]));
        Self {
            ecvds,
            targets,
            lanes,
            target_lanes,
        }
    }

    fn range(&self, group: EdgeGroup) -> Range<usize> {
        match group {
            EdgeGroup::Every => 0..self.ecvds.len(),
            EdgeGroup::Target => 0..self.targets,
            EdgeGroup::Clutter => self.targets..self.ecvds.len(),
        }
    }

    /// The ECVDs of `group`, world frame, in the order the sums read them.
    pub fn ecvds(&self, group: EdgeGroup) -> &[Ecvd] {
        &self.ecvds[self.range(group)]
    }

    /// How many edges `group` has.
    pub fn len(&self, group: EdgeGroup) -> usize {
        self.range(group).len()
    }

    /// Whether `group` has no edge.
    pub fn is_empty(&self, group: EdgeGroup) -> bool {
        self.range(group).is_empty()
    }

    /// [`detractor::reaching_field`](super::detractor::reaching_field) over `group` at `q`
    /// (world frame): `Σ r_i c_hi / Σ r_i`, without the strength. Compiled for AVX2 where the
    /// CPU has it: each group of four edges in one register instead of two, and with the fused
    /// exponential where it also has FMA (the same terms, rounded differently).
    pub fn reaching_field(
        &self,
        scratch: &mut FieldScratch,
        group: EdgeGroup,
        q: &Point3<f64>,
        params: &DetractorParams,
    ) -> Vector3<f64> {
        struct Work<'a> {
            edges: &'a DetractorEdges,
            scratch: &'a mut FieldScratch,
            group: EdgeGroup,
            q: &'a Point3<f64>,
            params: &'a DetractorParams,
        }
        impl simd::WithExponential for Work<'_> {
            type Output = Vector3<f64>;
            #[inline(always)]
            fn run<E: Exponential>(self) -> Vector3<f64> {
                self.edges
                    .reaching_sums::<E>(self.scratch, self.group, self.q, self.params)
            }
        }
        simd::vectorized_with_exponential(Work {
            edges: self,
            scratch,
            group,
            q,
            params,
        })
    }

    #[inline(always)]
    fn reaching_sums<E: Exponential>(
        &self,
        scratch: &mut FieldScratch,
        group: EdgeGroup,
        q: &Point3<f64>,
        params: &DetractorParams,
    ) -> Vector3<f64> {
        if self.is_empty(group) {
            return Vector3::zeros();
        }
        let lanes = match group {
            EdgeGroup::Every => &self.lanes[..],
            EdgeGroup::Target => &self.lanes[..self.target_lanes],
            EdgeGroup::Clutter => &self.lanes[self.target_lanes..],
        };
        let h = params.reach_weight_scale;
        let q = [q.x, q.y, q.z];
        let log_weights = &mut scratch.log_weights;
        log_weights.clear();
        let mut top = [f64::NEG_INFINITY; LANES];
        // A loop rather than an iterator adapter, so that it inlines into the AVX2 function.
        for e in lanes {
            let l = std::array::from_fn(|j| {
                let (dx, dy, dz) = (
                    e.position[0][j] - q[0],
                    e.position[1][j] - q[1],
                    e.position[2][j] - q[2],
                );
                -h * (dx * dx + dy * dy + dz * dz)
            });
            raise(&mut top, &l);
            log_weights.push(l);
        }
        let max = largest(&top);
        let floor = max - LOG_WEIGHT_CUTOFF;
        let inv_var = 1.0 / (params.reach_width * params.reach_width);
        let gain = params.reach_scale * inv_var;
        // Per lane: Σ r c_x, Σ r c_y, Σ r c_z, Σ r.
        let mut sums = [[0.0; LANES]; 4];
        for (e, l) in lanes.iter().zip(log_weights.iter()) {
            if past_cut_off(l, floor) {
                continue;
            }
            // The lane index reads six coordinate arrays and writes four sums in step.
            #[allow(clippy::needless_range_loop)]
            for j in 0..LANES {
                // Weights past the cut-off count as zero, as the reference sum skips them.
                let r = E::exp(l[j] - max);
                let r = if l[j] < floor { 0.0 } else { r };
                let rx = q[0] - e.position[0][j];
                let ry = q[1] - e.position[1][j];
                let rz = q[2] - e.position[2][j];
                let (ex, ey, ez) = (e.direction[0][j], e.direction[1][j], e.direction[2][j]);
                let t = rx * ex + ry * ey + rz * ez;
                let (dx, dy, dz) = (rx - ex * t, ry - ey * t, rz - ez * t);
                let g = gain * E::exp(-0.5 * (dx * dx + dy * dy + dz * dz) * inv_var);
                sums[0][j] += dx * g * r;
                sums[1][j] += dy * g * r;
                sums[2][j] += dz * g * r;
                sums[3][j] += r;
            }
        }
        let [x, y, z, den] = sums.map(|s| s.iter().sum::<f64>());
        Vector3::new(x, y, z) / den
    }

    /// [`detractor::finger_field`](super::detractor::finger_field) over every edge for a tip at
    /// `tip` (world frame) of a finger whose frame has rotation `world_from_finger`, each target
    /// edge's term with gain `gains.target` and each clutter edge's with `gains.clutter`:
    /// `Σ r_i g_i c_fi / Σ r_i`, without the strength; positive values open the finger.
    pub fn finger_field(
        &self,
        scratch: &mut FieldScratch,
        gains: FingerGains,
        tip: &Point3<f64>,
        world_from_finger: &Matrix3<f64>,
        params: &DetractorParams,
    ) -> f64 {
        struct Work<'a> {
            edges: &'a DetractorEdges,
            scratch: &'a mut FieldScratch,
            gains: FingerGains,
            tip: &'a Point3<f64>,
            world_from_finger: &'a Matrix3<f64>,
            params: &'a DetractorParams,
        }
        impl simd::WithExponential for Work<'_> {
            type Output = f64;
            #[inline(always)]
            fn run<E: Exponential>(self) -> f64 {
                let (gains, tip, r) = (self.gains, self.tip, self.world_from_finger);
                self.edges
                    .finger_sums::<E>(self.scratch, gains, tip, r, self.params)
            }
        }
        simd::vectorized_with_exponential(Work {
            edges: self,
            scratch,
            gains,
            tip,
            world_from_finger,
            params,
        })
    }

    #[inline(always)]
    fn finger_sums<E: Exponential>(
        &self,
        scratch: &mut FieldScratch,
        gains: FingerGains,
        tip: &Point3<f64>,
        world_from_finger: &Matrix3<f64>,
        params: &DetractorParams,
    ) -> f64 {
        if self.ecvds.is_empty() {
            return 0.0;
        }
        let lanes = &self.lanes[..];
        let target_lanes = self.target_lanes;
        // r_i = exp(−(v_i − p)ᵀ H (v_i − p)) with H diagonal in the finger frame: H_world = R H Rᵀ.
        let h = Matrix3::from_diagonal(&Vector3::from(params.finger_weight_scales));
        let m = world_from_finger * h * world_from_finger.transpose();
        let m = [
            [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
            [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
            [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
        ];
        let p = [tip.x, tip.y, tip.z];
        let log_weights = &mut scratch.log_weights;
        log_weights.clear();
        let mut top = [f64::NEG_INFINITY; LANES];
        for e in lanes {
            let l = std::array::from_fn(|j| {
                let rx = e.position[0][j] - p[0];
                let ry = e.position[1][j] - p[1];
                let rz = e.position[2][j] - p[2];
                let hx = m[0][0] * rx + m[0][1] * ry + m[0][2] * rz;
                let hy = m[1][0] * rx + m[1][1] * ry + m[1][2] * rz;
                let hz = m[2][0] * rx + m[2][1] * ry + m[2][2] * rz;
                -(rx * hx + ry * hy + rz * hz)
            });
            raise(&mut top, &l);
            log_weights.push(l);
        }
        let max = largest(&top);
        let floor = max - LOG_WEIGHT_CUTOFF;
        let inv_length = 1.0 / params.finger_edge_length;
        // Per lane: Σ r g c, Σ r.
        let mut sums = [[0.0; LANES]; 2];
        for (k, (e, l)) in lanes.iter().zip(log_weights.iter()).enumerate() {
            if past_cut_off(l, floor) {
                continue;
            }
            let gain = if k < target_lanes {
                gains.target
            } else {
                gains.clutter
            };
            if gain == 0.0 {
                // The group only dilutes the field (its terms add +0 to Σ r g c, which leaves
                // the sum's bits as they are): its weights without its edge terms.
                for j in 0..LANES {
                    let r = E::exp(l[j] - max);
                    sums[1][j] += if l[j] < floor { 0.0 } else { r };
                }
                continue;
            }
            #[allow(clippy::needless_range_loop)]
            for j in 0..LANES {
                let r = E::exp(l[j] - max);
                let r = if l[j] < floor { 0.0 } else { r };
                let rx = p[0] - e.position[0][j];
                let ry = p[1] - e.position[1][j];
                let rz = p[2] - e.position[2][j];
                let (ex, ey, ez) = (e.direction[0][j], e.direction[1][j], e.direction[2][j]);
                let t = rx * ex + ry * ey + rz * ez;
                let (dx, dy, dz) = (rx - ex * t, ry - ey * t, rz - ez * t);
                let d = (dx * dx + dy * dy + dz * dz).sqrt() * inv_length;
                // ρ eᵈ/(1 + eᵈ)² written with e⁻ᵈ so that it cannot overflow for distant edges.
                let en = E::exp(-d);
                let c = params.finger_scale * en / ((1.0 + en) * (1.0 + en));
                sums[0][j] += gain * c * r;
                sums[1][j] += r;
            }
        }
        let [num, den] = sums.map(|s| s.iter().sum::<f64>());
        num / den
    }
}

/// Side of the cells that order a group's edges before they are packed four by four, m.
const ORDER_CELL: f64 = 0.05;

/// `edges` packed four by four in the order of their 5 cm cells (x, then y, then z): the four
/// edges of a lane group lie close together, so that far from the hand all four fall past the
/// cut-off at once and the group is skipped.
fn lanes_of(edges: &[Ecvd]) -> Vec<EdgeLanes> {
    let cell = |e: &Ecvd| e.position().coords.map(|c| (c / ORDER_CELL).floor() as i64);
    let mut order: Vec<(nalgebra::Vector3<i64>, usize)> = edges
        .iter()
        .enumerate()
        .map(|(i, e)| (cell(e), i))
        .collect();
    order.sort_by_key(|(c, i)| (c.x, c.y, c.z, *i));
    let sorted: Vec<Ecvd> = order.iter().map(|&(_, i)| edges[i]).collect();
    sorted.chunks(LANES).map(EdgeLanes::of).collect()
}

/// The largest of the per-lane largest log-weights; padding never is one, as long as a real edge
/// lies within 1000 km of the hand.
#[inline(always)]
fn largest(top: &[f64; LANES]) -> f64 {
    top.iter()
        .fold(f64::NEG_INFINITY, |m, &t| if t > m { t } else { m })
}

/// Raises each lane's largest log-weight in `top` to the group's `l`.
#[inline(always)]
fn raise(top: &mut [f64; LANES], l: &[f64; LANES]) {
    for (t, &l) in top.iter_mut().zip(l) {
        *t = if l > *t { l } else { *t };
    }
}

/// Whether all four log-weights of a group lie past the cut-off `floor`: the group adds nothing.
#[inline(always)]
fn past_cut_off(l: &[f64; LANES], floor: f64) -> bool {
    l.iter().all(|&l| l < floor)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::detractor::{self, Scratch};
    use nalgebra::Rotation3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// `n` edges with random directions in a cube of half-width `spread` around `centre`.
    fn cloud(rng: &mut ChaCha8Rng, n: usize, centre: Point3<f64>, spread: f64) -> Vec<Ecvd> {
        (0..n)
            .map(|_| {
                let p = centre + Vector3::from_fn(|_, _| rng.random_range(-spread..spread));
                let d = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
                Ecvd::new(p, d + Vector3::new(0.0, 0.0, 1e-3)).unwrap()
            })
            .collect()
    }

    #[test]
    fn groups_keep_the_given_order_target_first() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let ecvds = cloud(&mut rng, 7, Point3::origin(), 0.1);
        // The flags stop short of the list: the last ECVDs are the target's.
        let flags = [true, false, true, false, false];
        let edges = DetractorEdges::new(&ecvds, &flags);
        let pick = |idx: &[usize]| idx.iter().map(|&i| ecvds[i]).collect::<Vec<_>>();
        assert_eq!(edges.ecvds(EdgeGroup::Target), pick(&[1, 3, 4, 5, 6]));
        assert_eq!(edges.ecvds(EdgeGroup::Clutter), pick(&[0, 2]));
        assert_eq!(edges.ecvds(EdgeGroup::Every), pick(&[1, 3, 4, 5, 6, 0, 2]));
        assert!(DetractorEdges::new(&ecvds, &[]).is_empty(EdgeGroup::Clutter));
    }

    #[test]
    fn fast_sums_equal_the_reference_sums_within_rounding() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut ecvds = cloud(&mut rng, 600, Point3::new(0.58, 0.1, 0.2), 0.05);
        ecvds.extend(cloud(&mut rng, 403, Point3::new(0.4, -0.1, 0.2), 0.3));
        let flags: Vec<bool> = (0..ecvds.len()).map(|i| i >= 600).collect();
        let edges = DetractorEdges::new(&ecvds, &flags);
        let mut fields = FieldScratch::default();
        let params = DetractorParams::default();
        let mut scratch = Scratch::default();
        let reach_peak = params.reach_scale / params.reach_width * (-0.5f64).exp();
        let finger_peak = params.finger_scale / 4.0;
        for k in 0..200 {
            // Points near the object, inside the clutter and far from everything.
            let q = Point3::new(0.1, -0.4, 0.0)
                + Vector3::from_fn(|_, _| rng.random_range(0.0..1.0)) * (0.3 + k as f64 / 200.0);
            let turn =
                Rotation3::from_scaled_axis(Vector3::from_fn(|_, _| rng.random_range(-2.0..2.0)));
            for group in [EdgeGroup::Every, EdgeGroup::Target, EdgeGroup::Clutter] {
                let exact =
                    detractor::reaching_field(&q, edges.ecvds(group), &params, &mut scratch);
                let fast = edges.reaching_field(&mut fields, group, &q, &params);
                assert!(
                    (fast - exact).norm() <= 1e-12 * reach_peak,
                    "{group:?} at {q:?}: {fast:?} vs {exact:?}"
                );
            }
            let r = *turn.matrix();
            for gains in [(1.0, 0.0), (0.0, -1.0), (16.5, -8.0)] {
                let gains = FingerGains {
                    target: gains.0,
                    clutter: gains.1,
                };
                let every = edges.ecvds(EdgeGroup::Every).to_vec();
                let per_edge = gains.per_edge(&edges);
                let exact =
                    detractor::finger_field(&q, &r, &every, &per_edge, &params, &mut scratch);
                let fast = edges.finger_field(&mut fields, gains, &q, &r, &params);
                let peak = finger_peak * gains.target.abs().max(gains.clutter.abs());
                assert!(
                    (fast - exact).abs() <= 1e-12 * peak,
                    "{gains:?} at {q:?}: {fast} vs {exact}"
                );
            }
        }
    }
}
