//! Gaussian-process regression of the reward with a squared-exponential kernel (Section 2.2).
//!
//! k(x, y) = σ_a² exp(−½ (x−y)ᵀ W (x−y)) with W = diag(1/width²). Internally every input is
//! stored in scaled coordinates `z_i = x_i / width_i`, in which the kernel is isotropic with unit
//! width; gradients reported by [`Gp::probe`] are with respect to z.
//!
//! The model keeps the Cholesky factor L of `K + σ_s² I`, its inverse `L⁻¹` and the precision
//! matrix `A = (K + σ_s² I)⁻¹ = L⁻ᵀ L⁻¹`, and extends all three by one row per observation in
//! O(N²): a new row r of `L⁻¹` adds `r rᵀ` to A. The explicit A lets the mode search evaluate
//! many points at once as one matrix product.

use super::square::Square;
use crate::numeric::{Fused, Plain, kernel_values, simd};
use nalgebra::{DMatrix, DMatrixView, DVector};
use rayon::prelude::*;

/// Probe points whose products with the precision matrix are rounded alike: matrixmultiply's
/// (fused) for a chunk of more than five, nalgebra's own below (see `simd::Rounding`). Once the
/// size of a parallel task, kept so that every result stays what it was.
const PROBE_CHUNK: usize = 64;
/// Points × stored inputs from which a batch of probes is divided over the threads: at N = 100,
/// ten points (each thread's share, five 100 × 100 products, is about 5 µs; 6-D asks at N = 100
/// were 4 % faster than from 2000, 5–10 % faster than from 5000 or 10 000).
const PARALLEL_WORK: usize = 1000;
/// The fewest points per thread for a batch to be divided by points rather than by rows.
const MIN_POINTS_PER_THREAD: usize = 4;
/// Points per parallel task of [`Gp::predict_scaled`]: a plot has thousands, and each task's
/// products repack L⁻¹, so its tasks are larger than the search's.
const PREDICT_CHUNK: usize = 512;
/// Rows of L⁻¹ multiplied at once by [`Gp::predict_scaled`]: smaller blocks skip more of the
/// upper triangle's zeros, larger ones keep the products efficient.
const PREDICT_BLOCK: usize = 64;
/// Largest number of jitter increases tried before the model gives up on exactness.
const MAX_JITTER_TRIES: usize = 12;

/// The mean, latent variance and their gradients (in scaled coordinates) at one point.
#[derive(Debug, Clone)]
pub struct Probe {
    /// Posterior mean μ of the reward.
    pub mean: f64,
    /// Posterior variance σ² of the latent reward (not including observation noise); never
    /// negative.
    pub var: f64,
    /// ∂μ/∂z.
    pub grad_mean: DVector<f64>,
    /// ∂σ²/∂z.
    pub grad_var: DVector<f64>,
}

impl Probe {
    /// Latent standard deviation σ = √σ².
    pub fn std(&self) -> f64 {
        self.var.sqrt()
    }
}

/// A GP posterior over rewards, conditioned on the observations told so far.
#[derive(Debug, Clone)]
pub struct Gp {
    widths: Vec<f64>,
    signal_var: f64,
    noise_var: f64,
    /// Extra diagonal added after a factorisation failed; 0 when none was needed.
    jitter: f64,
    /// Observed inputs in scaled coordinates, one column per observation.
    z: DMatrix<f64>,
    /// The same inputs by coordinate: `coords[i][j]` is coordinate i of input j, so that the
    /// distances of a point to every input are computed over contiguous rows.
    coords: Vec<Vec<f64>>,
    /// Observed rewards.
    t: DVector<f64>,
    chol: Square,
    chol_inv: Square,
    precision: Square,
    alpha: DVector<f64>,
}

impl Gp {
    /// An empty model with prior std `signal_std`, noise std `noise_std` and one kernel width per
    /// input dimension. The caller validates the numbers (see `LearnerParams::validate`).
    pub fn new(signal_std: f64, noise_std: f64, widths: Vec<f64>) -> Self {
        let d = widths.len();
        Self {
            widths,
            signal_var: signal_std * signal_std,
            noise_var: noise_std * noise_std,
            jitter: 0.0,
            z: DMatrix::zeros(d, 0),
            coords: vec![Vec::new(); d],
            t: DVector::zeros(0),
            chol: Square::empty(),
            chol_inv: Square::empty(),
            precision: Square::empty(),
            alpha: DVector::zeros(0),
        }
    }

    /// A model of `observations` (input, reward) fitted in one factorisation: O(N³).
    pub fn with_data<'a>(
        signal_std: f64,
        noise_std: f64,
        widths: Vec<f64>,
        observations: impl IntoIterator<Item = (&'a [f64], f64)>,
    ) -> Self {
        let mut gp = Self::new(signal_std, noise_std, widths);
        let (mut cols, mut ts) = (Vec::new(), Vec::new());
        for (x, r) in observations {
            cols.push(gp.scale(x));
            ts.push(r);
        }
        if !cols.is_empty() {
            gp.z = DMatrix::from_columns(&cols);
            for (i, c) in gp.coords.iter_mut().enumerate() {
                c.extend(cols.iter().map(|z| z[i]));
            }
            gp.t = DVector::from_vec(ts);
            gp.refactor();
        }
        gp
    }

    /// Number of input dimensions.
    pub fn dim(&self) -> usize {
        self.widths.len()
    }

    /// Number of observations.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True before the first observation.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Kernel widths, in input units.
    pub fn widths(&self) -> &[f64] {
        &self.widths
    }

    /// Prior variance σ_a².
    pub fn signal_var(&self) -> f64 {
        self.signal_var
    }

    /// Noise variance σ_s² plus any jitter that was needed to factorise.
    pub fn effective_noise_var(&self) -> f64 {
        self.noise_var + self.jitter
    }

    /// Jitter added to the diagonal after a failed factorisation (0 when none was needed).
    pub fn jitter(&self) -> f64 {
        self.jitter
    }

    /// α = (K + σ_s² I)⁻¹ t.
    pub fn alpha(&self) -> &DVector<f64> {
        &self.alpha
    }

    /// Observed rewards t.
    pub fn rewards(&self) -> &DVector<f64> {
        &self.t
    }

    /// Observed inputs in scaled coordinates, one column each.
    pub fn scaled_inputs(&self) -> &DMatrix<f64> {
        &self.z
    }

    /// Diagonal of the Cholesky factor of `K + σ_s² I` (for the log determinant).
    pub fn chol_diagonal(&self) -> DVector<f64> {
        self.chol.view().diagonal()
    }

    /// The precision matrix `(K + σ_s² I)⁻¹`.
    pub fn precision(&self) -> DMatrixView<'_, f64> {
        self.precision.view()
    }

    /// Scaled coordinates `z_i = x_i / width_i` of an input.
    pub fn scale(&self, x: &[f64]) -> DVector<f64> {
        DVector::from_iterator(x.len(), x.iter().zip(&self.widths).map(|(v, w)| v / w))
    }

    /// Input coordinates of a scaled point.
    pub fn unscale(&self, z: &DVector<f64>) -> Vec<f64> {
        z.iter().zip(&self.widths).map(|(v, w)| v * w).collect()
    }

    /// k(z, z_j) for a scaled point and the j-th stored input.
    fn kernel_to_column(&self, z: &DVector<f64>, j: usize) -> f64 {
        let sq: f64 = z
            .iter()
            .zip(self.z.column(j).iter())
            .map(|(a, b)| (a - b) * (a - b))
            .sum();
        self.signal_var * crate::numeric::exp_nonpositive(-0.5 * sq)
    }

    /// Adds one observation in O(N²), extending the Cholesky factor by one row. Falls back to a
    /// full refactorisation with more jitter if the new pivot is not safely positive.
    pub fn push(&mut self, x: &[f64], reward: f64) {
        let z_new = self.scale(x);
        let n = self.len();
        let b = DVector::from_fn(n, |j, _| self.kernel_to_column(&z_new, j));
        let c = self.signal_var + self.noise_var + self.jitter;

        let mut z = std::mem::replace(&mut self.z, DMatrix::zeros(0, 0));
        z = z.insert_column(n, 0.0);
        z.set_column(n, &z_new);
        self.z = z;
        for (c, v) in self.coords.iter_mut().zip(z_new.iter()) {
            c.push(*v);
        }
        let t = std::mem::replace(&mut self.t, DVector::zeros(0));
        self.t = t.insert_row(n, reward);

        let l = self
            .chol
            .view()
            .solve_lower_triangular(&b)
            .unwrap_or_else(|| DVector::from_element(n, f64::NAN));
        let pivot_sq = c - l.norm_squared();
        // The pivot is σ_s² plus the latent posterior variance at the new point, so it is at
        // least σ_s² in exact arithmetic; far below that, rounding has taken over.
        if !(pivot_sq.is_finite() && pivot_sq > 1e-3 * self.noise_var) {
            self.refactor();
            return;
        }
        let pivot = pivot_sq.sqrt();

        let mut chol = self.chol.grow();
        for j in 0..n {
            chol[(n, j)] = l[j];
        }
        chol[(n, n)] = pivot;

        // New row of L⁻¹: [−lᵀ L⁻¹ / pivot, 1 / pivot].
        let mut r = DVector::zeros(n + 1);
        let head = self.chol_inv.view().tr_mul(&l) / -pivot;
        r.rows_mut(0, n).copy_from(&head);
        r[n] = 1.0 / pivot;
        self.chol_inv.grow().row_mut(n).copy_from(&r.transpose());

        self.precision.grow().ger(1.0, &r, &r, 1.0);

        let alpha = std::mem::replace(&mut self.alpha, DVector::zeros(0));
        let mut alpha = alpha.insert_row(n, 0.0);
        alpha.axpy(r.dot(&self.t), &r, 1.0);
        self.alpha = alpha;
    }

    /// Gram matrix of the stored inputs (without noise).
    pub fn gram(&self) -> DMatrix<f64> {
        let n = self.len();
        let mut k = DMatrix::zeros(n, n);
        for i in 0..n {
            for j in 0..=i {
                let v = self.kernel_to_column(&self.z.column(i).clone_owned(), j);
                k[(i, j)] = v;
                k[(j, i)] = v;
            }
        }
        k
    }

    /// Refactorises `K + (σ_s² + jitter) I` from scratch, raising the jitter until the Cholesky
    /// factorisation succeeds: O(N³).
    fn refactor(&mut self) {
        let n = self.len();
        let k = self.gram();
        let mut jitter = self.jitter;
        for _ in 0..MAX_JITTER_TRIES {
            let mut m = k.clone();
            for i in 0..n {
                m[(i, i)] += self.noise_var + jitter;
            }
            if let Some(ch) = m.cholesky() {
                let l = ch.l();
                if l.diagonal().iter().all(|d| d.is_finite() && *d > 0.0) {
                    let l_inv = l
                        .solve_lower_triangular(&DMatrix::identity(n, n))
                        .expect("a Cholesky factor with a positive diagonal is invertible");
                    let precision = l_inv.tr_mul(&l_inv);
                    self.alpha = &precision * &self.t;
                    self.precision = Square::from_matrix(precision);
                    self.chol = Square::from_matrix(l);
                    self.chol_inv = Square::from_matrix(l_inv);
                    self.jitter = jitter;
                    return;
                }
            }
            jitter = if jitter == 0.0 {
                1e-10 * self.signal_var.max(self.noise_var)
            } else {
                jitter * 10.0
            };
        }
        // Only reachable when the inputs themselves are broken: the caller checks they are
        // finite, and with σ_s² > 0 the matrix is positive definite.
        unreachable!("K + σ_s² I could not be factorised even with jitter {jitter}");
    }

    /// μ, σ² and their gradients at one input point.
    pub fn probe_x(&self, x: &[f64]) -> Probe {
        self.probe(std::slice::from_ref(&self.scale(x)))
            .pop()
            .expect("one probe per point")
    }

    /// μ and σ (the latent standard deviation) at an input point.
    pub fn predict(&self, x: &[f64]) -> (f64, f64) {
        let p = self.probe_x(x);
        (p.mean, p.std())
    }

    /// μ, σ² and their gradients at many scaled points, evaluated in parallel chunks; each chunk
    /// is one matrix product with the precision matrix.
    pub fn probe(&self, zs: &[DVector<f64>]) -> Vec<Probe> {
        self.probe_with_distances(zs)
            .into_iter()
            .map(|(p, _)| p)
            .collect()
    }

    /// Like [`Gp::probe`], with each point's squared distances to the stored inputs (in the
    /// order of [`Gp::scaled_inputs`]'s columns), which the mode search's step bound reads.
    pub(crate) fn probe_with_distances(&self, zs: &[DVector<f64>]) -> Vec<(Probe, Vec<f64>)> {
        let n = self.len();
        let rounding_of = |chunk: &[DVector<f64>]| simd::Rounding::of_nalgebra(n, n, chunk.len());
        if !simd::has_fma() {
            // nalgebra's product rounds each chunk as its own shape says, so without the FMA
            // kernels the chunks stay whole: one task each, a batch of one chunk on the
            // calling thread (handing it to the pool costs more than a small product).
            if zs.len() <= PROBE_CHUNK {
                return self.probe_chunk(zs, rounding_of(zs), false);
            }
            return zs
                .par_chunks(PROBE_CHUNK)
                .flat_map_iter(|chunk| self.probe_chunk(chunk, rounding_of(chunk), false))
                .collect();
        }
        // With them, each chunk of PROBE_CHUNK points is still rounded as its one product
        // with the precision matrix was (`simd::Rounding`), and how a round is divided over
        // the threads changes no result. A small batch stays on the calling thread.
        let threads = rayon::current_num_threads();
        let parallel = threads > 1 && zs.len() * n >= PARALLEL_WORK;
        // A batch of a few points divides its product with the precision matrix by rows
        // instead (divided by points, every thread would stream all of the matrix).
        let by_rows = parallel && zs.len() < threads * MIN_POINTS_PER_THREAD;
        let parts = if parallel && !by_rows { threads } else { 1 };
        // Runs of consecutive chunks with the same rounding (all but a last chunk of at most
        // five points), each cut into as many pieces as there are threads: one product per
        // piece, so matrixmultiply copies the precision matrix into its panels once per piece.
        let mut runs: Vec<(usize, usize, simd::Rounding)> = Vec::new();
        for (c, chunk) in zs.chunks(PROBE_CHUNK).enumerate() {
            let rounding = rounding_of(chunk);
            let start = c * PROBE_CHUNK;
            match runs.last_mut() {
                Some((_, end, r)) if *r == rounding => *end = start + chunk.len(),
                _ => runs.push((start, start + chunk.len(), rounding)),
            }
        }
        let per_part = zs.len().div_ceil(parts).max(1);
        let mut pieces = Vec::new();
        for (start, end, rounding) in runs {
            let run = &zs[start..end];
            let count = run.len().div_ceil(per_part);
            let len = run.len().div_ceil(count);
            pieces.extend(run.chunks(len).map(|piece| (piece, rounding)));
        }
        if let [(piece, rounding)] = pieces[..] {
            return self.probe_chunk(piece, rounding, by_rows);
        }
        pieces
            .into_par_iter()
            .flat_map_iter(|(piece, rounding)| self.probe_chunk(piece, rounding, false))
            .collect()
    }

    /// Squared distances of the chunk's points to the stored inputs, N × B (one column per
    /// point), summed over the coordinates in order so that every caller sees the same values.
    #[inline(always)]
    fn squared_distances(&self, zs: &[DVector<f64>]) -> DMatrix<f64> {
        let n = self.len();
        let mut sq = DMatrix::zeros(n, zs.len());
        for (s, z) in zs.iter().enumerate() {
            let col = &mut sq.as_mut_slice()[s * n..(s + 1) * n];
            for (c, zc) in self.coords.iter().zip(z.iter()) {
                for (acc, &zj) in col.iter_mut().zip(c) {
                    let diff = zc - zj;
                    *acc += diff * diff;
                }
            }
        }
        sq
    }

    /// Squared distances of one scaled point to every stored input.
    pub(crate) fn squared_distances_to(&self, z: &DVector<f64>) -> Vec<f64> {
        self.squared_distances(std::slice::from_ref(z))
            .as_slice()
            .to_vec()
    }

    /// Kernel values σ_a² exp(−½ ρ²) from squared distances, one matrix of them.
    #[inline(always)]
    fn kernel_from_squared(&self, fma: Option<simd::Fma>, sq: &DMatrix<f64>) -> DMatrix<f64> {
        let mut k = DMatrix::zeros(sq.nrows(), sq.ncols());
        self.kernel_values_into(fma, sq.as_slice(), k.as_mut_slice());
        k
    }

    /// Kernel values from squared distances into `out`: with the FMA token (only inside
    /// [`simd::vectorized`]) by the fused exponential, within the same few ulp of the true
    /// exponential as the plain one used otherwise.
    #[inline(always)]
    fn kernel_values_into(&self, fma: Option<simd::Fma>, sq: &[f64], out: &mut [f64]) {
        match fma {
            Some(_) => kernel_values::<Fused>(sq, self.signal_var, out),
            None => kernel_values::<Plain>(sq, self.signal_var, out),
        }
    }

    /// One chunk's probes, compiled for AVX2 and FMA where the CPU has them: the product rounds
    /// as the baseline build's (see [`crate::numeric::simd`]); the kernel values use the fused
    /// exponential there, within a few ulp of the plain one.
    fn probe_chunk(
        &self,
        zs: &[DVector<f64>],
        rounding: simd::Rounding,
        by_rows: bool,
    ) -> Vec<(Probe, Vec<f64>)> {
        struct Chunk<'a> {
            gp: &'a Gp,
            zs: &'a [DVector<f64>],
            rounding: simd::Rounding,
            by_rows: bool,
        }
        impl simd::Vectorizable for Chunk<'_> {
            type Output = Vec<(Probe, Vec<f64>)>;
            #[inline(always)]
            fn run(self, fma: Option<simd::Fma>) -> Self::Output {
                self.gp
                    .probe_chunk_with(fma, self.zs, self.rounding, self.by_rows)
            }
        }
        simd::vectorized(Chunk {
            gp: self,
            zs,
            rounding,
            by_rows,
        })
    }

    #[inline(always)]
    fn probe_chunk_with(
        &self,
        fma: Option<simd::Fma>,
        zs: &[DVector<f64>],
        rounding: simd::Rounding,
        by_rows: bool,
    ) -> Vec<(Probe, Vec<f64>)> {
        let n = self.len();
        let d = self.dim();
        if n == 0 {
            return zs
                .iter()
                .map(|_| {
                    let p = Probe {
                        mean: 0.0,
                        var: self.signal_var,
                        grad_mean: DVector::zeros(d),
                        grad_var: DVector::zeros(d),
                    };
                    (p, Vec::new())
                })
                .collect();
        }
        let b = zs.len();
        let sq = self.squared_distances(zs);
        // Kernel vectors of the chunk's points, one column per point.
        let kx = self.kernel_from_squared(fma, &sq);
        // The one O(N²) part: β = A k for every point, as one matrix product.
        let beta = if by_rows {
            simd::mat_mul_by_rows(fma, self.precision.columns(), &kx, rounding)
        } else {
            simd::mat_mul(fma, self.precision.columns(), &kx, rounding)
        };
        let mut weights = ProbeWeights::new(n);
        // Plain loops rather than iterator adapters: a closure's body is not inlined into the
        // AVX2 function the chunk runs in (see `numeric::simd`), so it would stay SSE2 code.
        let mut out = Vec::with_capacity(b);
        for (s, z) in zs.iter().enumerate() {
            let k = &kx.as_slice()[s * n..(s + 1) * n];
            let bt = &beta.as_slice()[s * n..(s + 1) * n];
            let p = self.probe_from(&mut weights, z, k, bt);
            out.push((p, sq.as_slice()[s * n..(s + 1) * n].to_vec()));
        }
        out
    }

    /// μ, σ² and their gradients at a point with kernel vector `k` and β = A k.
    #[inline(always)]
    fn probe_from(&self, w: &mut ProbeWeights, z: &DVector<f64>, k: &[f64], bt: &[f64]) -> Probe {
        let (n, d) = (self.len(), self.dim());
        let alpha = self.alpha.as_slice();
        // μ = Σ α_j k_j and kᵀβ = Σ β_j k_j; the same weights give the gradients, since
        // ∂k_j/∂z = k_j (z_j − z): weight the stored inputs, subtract the point.
        for j in 0..n {
            w.mean[j] = alpha[j] * k[j];
            w.var[j] = bt[j] * k[j];
        }
        let mean = sum(&w.mean);
        let kb = sum(&w.var);
        let var = (self.signal_var - kb).max(0.0);
        let mut grad_mean = DVector::zeros(d);
        let mut grad_var = DVector::zeros(d);
        for i in 0..d {
            grad_mean[i] = dot(&w.mean, &self.coords[i]) - z[i] * mean;
            grad_var[i] = -2.0 * (dot(&w.var, &self.coords[i]) - z[i] * kb);
        }
        Probe {
            mean,
            var,
            grad_mean,
            grad_var,
        }
    }

    /// Like [`Gp::probe_with_distances`] at stored inputs (by index), in O(N d) each instead of
    /// O(N²): there k = K e_j, so β = A k = A (K + σ_s² I − σ_s² I) e_j = e_j − σ_s² A e_j, a
    /// column of the precision matrix. (In exact arithmetic the same as the product; in floating
    /// point it differs from it by about the condition number times the rounding unit.)
    pub(crate) fn probe_inputs(&self, inputs: &[usize]) -> Vec<(Probe, Vec<f64>)> {
        struct Inputs<'a> {
            gp: &'a Gp,
            inputs: &'a [usize],
        }
        impl simd::Vectorizable for Inputs<'_> {
            type Output = Vec<(Probe, Vec<f64>)>;
            #[inline(always)]
            fn run(self, fma: Option<simd::Fma>) -> Self::Output {
                self.gp.probe_inputs_with(fma, self.inputs)
            }
        }
        let n = self.len();
        // A point costs O(N d) here, not O(N²): only many of them are worth the other thread.
        if inputs.len() * n < PARALLEL_WORK * 8 || rayon::current_num_threads() < 2 {
            return simd::vectorized(Inputs { gp: self, inputs });
        }
        inputs
            .par_chunks(PROBE_CHUNK)
            .flat_map_iter(|chunk| {
                simd::vectorized(Inputs {
                    gp: self,
                    inputs: chunk,
                })
            })
            .collect()
    }

    #[inline(always)]
    fn probe_inputs_with(
        &self,
        fma: Option<simd::Fma>,
        inputs: &[usize],
    ) -> Vec<(Probe, Vec<f64>)> {
        let n = self.len();
        let noise = self.effective_noise_var();
        let precision = self.precision.columns();
        let mut weights = ProbeWeights::new(n);
        let mut k = vec![0.0; n];
        let mut bt = vec![0.0; n];
        let mut out = Vec::with_capacity(inputs.len());
        for &j in inputs {
            let z = self.z.column(j).clone_owned();
            let sq = self.squared_distances_to(&z);
            self.kernel_values_into(fma, &sq, &mut k);
            let col = &precision.data[j * precision.stride..j * precision.stride + n];
            for i in 0..n {
                bt[i] = -noise * col[i];
            }
            bt[j] += 1.0;
            let p = self.probe_from(&mut weights, &z, &k, &bt);
            out.push((p, sq));
        }
        out
    }

    /// μ and σ² (no gradients) at many scaled points, for plots: σ² = σ_a² − ‖L⁻¹k‖², where
    /// only the lower triangle of L⁻¹ is multiplied (in row blocks), a bit over half the work
    /// of a probe's product with the full precision matrix.
    pub fn predict_scaled(&self, zs: &[DVector<f64>]) -> Vec<(f64, f64)> {
        if zs.len() <= PREDICT_CHUNK {
            return self.predict_chunk(zs);
        }
        zs.par_chunks(PREDICT_CHUNK)
            .flat_map_iter(|chunk| self.predict_chunk(chunk))
            .collect()
    }

    fn predict_chunk(&self, zs: &[DVector<f64>]) -> Vec<(f64, f64)> {
        let n = self.len();
        if n == 0 {
            return zs.iter().map(|_| (0.0, self.signal_var)).collect();
        }
        // Outside `simd::vectorized`: the plain exponential.
        let kx = self.kernel_from_squared(None, &self.squared_distances(zs));
        let means = kx.tr_mul(&self.alpha);
        let mut norms = vec![0.0; zs.len()];
        // Row block [r0, r1) of L⁻¹ has nonzeros only in columns 0..r1.
        let blocks = n.div_ceil(PREDICT_BLOCK);
        for blk in 0..blocks {
            let r0 = blk * PREDICT_BLOCK;
            let r1 = (r0 + PREDICT_BLOCK).min(n);
            let v = self.chol_inv.view().view((r0, 0), (r1 - r0, r1)) * kx.rows(0, r1);
            for (s, acc) in norms.iter_mut().enumerate() {
                *acc += v.column(s).norm_squared();
            }
        }
        means
            .iter()
            .zip(norms)
            .map(|(&m, q)| (m, (self.signal_var - q).max(0.0)))
            .collect()
    }
}

/// The per-input weights α_j k_j and β_j k_j of one probe, reused across a chunk's points.
struct ProbeWeights {
    mean: Vec<f64>,
    var: Vec<f64>,
}

impl ProbeWeights {
    fn new(n: usize) -> Self {
        Self {
            mean: vec![0.0; n],
            var: vec![0.0; n],
        }
    }
}

/// Σ a_j b_j with four running sums, which the compiler keeps in vector registers.
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Σ a_j, as [`dot`] sums.
#[inline(always)]
fn sum(a: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let c = a.chunks_exact(4);
    let tail: f64 = c.remainder().iter().sum();
    for x in c {
        for l in 0..4 {
            acc[l] += x[l];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Second derivatives of μ and σ² (in scaled coordinates) at one point.
#[derive(Debug, Clone)]
pub struct Curvature {
    /// ∂²μ/∂z².
    pub hess_mean: DMatrix<f64>,
    /// ∂²σ²/∂z².
    pub hess_var: DMatrix<f64>,
}

impl Gp {
    /// ∂²μ and ∂²σ² at scaled points, in parallel: O(N² d) each, d times the cost of a probe, so
    /// the mode search asks for it only where an ascent stops.
    ///
    /// With `r_j = z_j − z`, `∂k_j = k_j r_j` and `∂²k_j = k_j (r_j r_jᵀ − I)`:
    /// `∂²μ = Σ α_j k_j (r_j r_jᵀ − I)` and, from σ² = σ_a² − kᵀAk with β = Ak and J the matrix
    /// whose rows are `k_j r_jᵀ`, `∂²σ² = −2 (Jᵀ A J + Σ β_j k_j (r_j r_jᵀ − I))`.
    pub fn curvature(&self, zs: &[DVector<f64>]) -> Vec<Curvature> {
        zs.par_iter().map(|z| self.curvature_at(z)).collect()
    }

    /// [`Gp::curvature_at_with`] compiled for AVX2 where the CPU has it, its two products with
    /// the precision matrix by [`simd::mat_mul`] in nalgebra's rounding for their shapes: the
    /// same bits as nalgebra's products and the baseline build's loops.
    fn curvature_at(&self, z: &DVector<f64>) -> Curvature {
        struct At<'a> {
            gp: &'a Gp,
            z: &'a DVector<f64>,
        }
        impl simd::Vectorizable for At<'_> {
            type Output = Curvature;
            #[inline(always)]
            fn run(self, fma: Option<simd::Fma>) -> Curvature {
                self.gp.curvature_at_with(fma, self.z)
            }
        }
        simd::vectorized(At { gp: self, z })
    }

    #[inline(always)]
    fn curvature_at_with(&self, fma: Option<simd::Fma>, z: &DVector<f64>) -> Curvature {
        let (n, d) = (self.len(), self.dim());
        let mut hess_mean = DMatrix::zeros(d, d);
        let mut hess_var = DMatrix::zeros(d, d);
        if n == 0 {
            return Curvature {
                hess_mean,
                hess_var,
            };
        }
        let r = DMatrix::from_fn(n, d, |j, i| self.z[(i, j)] - z[i]);
        let k = DVector::from_fn(n, |j, _| {
            self.signal_var * crate::numeric::exp_nonpositive(-0.5 * r.row(j).norm_squared())
        });
        let precision = self.precision.columns();
        let product = |b: &DMatrix<f64>| {
            let rounding = simd::Rounding::of_nalgebra(n, n, b.ncols());
            simd::mat_mul(fma, precision, b, rounding)
        };
        let beta = product(&DMatrix::from_column_slice(n, 1, k.as_slice()));
        let beta = DVector::from_column_slice(beta.as_slice());
        let mut jac = r.clone();
        for j in 0..n {
            jac.row_mut(j).scale_mut(k[j]);
        }
        let a_jac = product(&jac);
        let jt_a_j = jac.tr_mul(&a_jac);
        // Σ w_j (r_j r_jᵀ − I) = Rᵀ diag(w) R − (Σ w) I for the weights w = α∘k and β∘k.
        let weighted = |w: &DVector<f64>| {
            let mut wr = r.clone();
            for j in 0..n {
                wr.row_mut(j).scale_mut(w[j]);
            }
            let mut m = r.tr_mul(&wr);
            for i in 0..d {
                m[(i, i)] -= w.sum();
            }
            m
        };
        hess_mean += weighted(&k.component_mul(&self.alpha));
        hess_var -= (jt_a_j + weighted(&k.component_mul(&beta))) * 2.0;
        Curvature {
            hess_mean,
            hess_var,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// μ and σ² straight from the textbook formulas with a dense inverse.
    fn dense(
        xs: &[Vec<f64>],
        ts: &[f64],
        widths: &[f64],
        sa: f64,
        sn: f64,
        x: &[f64],
    ) -> (f64, f64) {
        let k = |a: &[f64], b: &[f64]| {
            let q: f64 = a
                .iter()
                .zip(b)
                .zip(widths)
                .map(|((a, b), w)| ((a - b) / w).powi(2))
                .sum();
            sa * sa * (-0.5 * q).exp()
        };
        let n = xs.len();
        let mut m = DMatrix::from_fn(n, n, |i, j| k(&xs[i], &xs[j]));
        for i in 0..n {
            m[(i, i)] += sn * sn;
        }
        let inv = m.try_inverse().unwrap();
        let kv = DVector::from_fn(n, |j, _| k(x, &xs[j]));
        let t = DVector::from_column_slice(ts);
        let mean = kv.dot(&(&inv * &t));
        let var = k(x, x) - kv.dot(&(&inv * &kv));
        (mean, var)
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]

        #[test]
        fn incremental_posterior_matches_dense_computation(
            d in 1usize..4,
            n in 1usize..30,
            seed in any::<u64>(),
        ) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let widths: Vec<f64> = (0..d).map(|_| rng.random_range(0.05..0.5)).collect();
            let xs: Vec<Vec<f64>> = (0..n).map(|_| (0..d).map(|_| rng.random::<f64>()).collect()).collect();
            let ts: Vec<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
            let mut gp = Gp::new(0.75, 0.1, widths.clone());
            for (x, t) in xs.iter().zip(&ts) {
                gp.push(x, *t);
            }
            let batch = Gp::with_data(0.75, 0.1, widths.clone(), xs.iter().map(|x| x.as_slice()).zip(ts.iter().copied()));
            for _ in 0..5 {
                let x: Vec<f64> = (0..d).map(|_| rng.random::<f64>()).collect();
                let (m, v) = dense(&xs, &ts, &widths, 0.75, 0.1, &x);
                let p = gp.probe_x(&x);
                prop_assert!((p.mean - m).abs() < 1e-8, "mean {} vs {}", p.mean, m);
                prop_assert!((p.var - v.max(0.0)).abs() < 1e-8, "var {} vs {}", p.var, v);
                prop_assert!(p.var >= 0.0);
                let q = batch.probe_x(&x);
                prop_assert!((q.mean - m).abs() < 1e-8 && (q.var - v.max(0.0)).abs() < 1e-8);
            }
        }

        #[test]
        fn gradients_match_finite_differences(seed in any::<u64>()) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let d = 3;
            let widths = vec![0.3, 0.2, 0.4];
            let mut gp = Gp::new(0.75, 0.1, widths);
            for _ in 0..12 {
                let x: Vec<f64> = (0..d).map(|_| rng.random::<f64>()).collect();
                gp.push(&x, rng.random::<f64>());
            }
            let z = DVector::from_fn(d, |_, _| rng.random::<f64>() * 3.0);
            let p = gp.probe(std::slice::from_ref(&z)).pop().unwrap();
            let h = 1e-6;
            for i in 0..d {
                let mut zp = z.clone();
                zp[i] += h;
                let mut zm = z.clone();
                zm[i] -= h;
                let pp = gp.probe(&[zp, zm]);
                let gm = (pp[0].mean - pp[1].mean) / (2.0 * h);
                let gv = (pp[0].var - pp[1].var) / (2.0 * h);
                prop_assert!((gm - p.grad_mean[i]).abs() < 1e-6);
                prop_assert!((gv - p.grad_var[i]).abs() < 1e-6);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 40, ..ProptestConfig::default() })]

        #[test]
        fn a_probe_at_a_stored_input_matches_the_product(
            seed in any::<u64>(),
            d in 1usize..7,
            n in 1usize..120,
            duplicate in any::<bool>(),
        ) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let widths: Vec<f64> = (0..d).map(|_| rng.random_range(0.05..0.4)).collect();
            let mut gp = Gp::new(0.75, rng.random_range(0.02..0.3), widths);
            let xs: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..d).map(|_| rng.random::<f64>()).collect())
                .collect();
            for x in &xs {
                gp.push(x, rng.random::<f64>());
            }
            if duplicate {
                // A repeated action: the same column twice in K.
                gp.push(&xs[0], rng.random::<f64>());
            }
            let inputs: Vec<usize> = (0..gp.len()).collect();
            let zs: Vec<DVector<f64>> = inputs.iter().map(|&j| gp.z.column(j).clone_owned()).collect();
            let shortcut = gp.probe_inputs(&inputs);
            let product = gp.probe_with_distances(&zs);
            let tol = 1e-9 * gp.signal_var();
            for ((a, sa), (b, sb)) in shortcut.iter().zip(&product) {
                prop_assert_eq!(sa, sb);
                prop_assert_eq!(a.mean.to_bits(), b.mean.to_bits());
                prop_assert_eq!(&a.grad_mean, &b.grad_mean);
                prop_assert!((a.var - b.var).abs() <= tol, "σ² {} against {}", a.var, b.var);
                for (ga, gb) in a.grad_var.iter().zip(b.grad_var.iter()) {
                    prop_assert!((ga - gb).abs() <= tol, "∂σ² {ga} against {gb}");
                }
            }
        }
    }

    #[test]
    fn curvature_matches_finite_differences_of_the_gradients() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut gp = Gp::new(0.75, 0.1, vec![0.3, 0.2, 0.4]);
        for _ in 0..15 {
            let x: Vec<f64> = (0..3).map(|_| rng.random::<f64>()).collect();
            gp.push(&x, rng.random::<f64>());
        }
        for _ in 0..5 {
            let z = DVector::from_fn(3, |_, _| rng.random::<f64>() * 3.0);
            let c = gp.curvature(std::slice::from_ref(&z)).pop().unwrap();
            let h = 1e-5;
            for i in 0..3 {
                let mut zp = z.clone();
                zp[i] += h;
                let mut zm = z.clone();
                zm[i] -= h;
                let pp = gp.probe(&[zp, zm]);
                for l in 0..3 {
                    let hm = (pp[0].grad_mean[l] - pp[1].grad_mean[l]) / (2.0 * h);
                    let hv = (pp[0].grad_var[l] - pp[1].grad_var[l]) / (2.0 * h);
                    assert!(
                        (hm - c.hess_mean[(l, i)]).abs() < 1e-6,
                        "{hm} {}",
                        c.hess_mean[(l, i)]
                    );
                    assert!(
                        (hv - c.hess_var[(l, i)]).abs() < 1e-6,
                        "{hv} {}",
                        c.hess_var[(l, i)]
                    );
                }
            }
        }
    }

    #[test]
    fn empty_model_returns_the_prior() {
        let gp = Gp::new(0.75, 0.1, vec![0.1, 0.1]);
        let (m, s) = gp.predict(&[0.3, 0.4]);
        assert_eq!(m, 0.0);
        assert!((s - 0.75).abs() < 1e-12);
    }

    #[test]
    fn repeated_identical_inputs_never_give_nan_or_negative_variance() {
        let mut gp = Gp::new(0.75, 1e-4, vec![0.1]);
        for i in 0..200 {
            gp.push(&[0.5], if i % 2 == 0 { 1.0 } else { 0.0 });
        }
        let p = gp.probe_x(&[0.5]);
        assert!(p.mean.is_finite() && p.var.is_finite() && p.var >= 0.0);
        assert!((p.mean - 0.5).abs() < 0.01);
    }
}
