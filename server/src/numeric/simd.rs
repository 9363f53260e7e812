//! AVX2 and FMA where the CPU has them, chosen at run time and without `unsafe` in our code
//! (pulp's `V3` token proves the features; code run through [`vectorized`] is compiled with them).
//!
//! The build targets baseline x86-64 (SSE2), so the compiler vectorises our loops two lanes
//! wide. Running the same code inside [`vectorized`] makes it four lanes wide with the same
//! operations in the same order: the results are bit for bit those of the baseline code (no
//! contraction into fused multiply-adds happens unless the code asks for one). [`mat_mul`] is
//! the one kernel written with explicit vectors: it rounds exactly as nalgebra's product does
//! on this CPU, so swapping it in changes no result (tests pin that).

use nalgebra::{DMatrix, DMatrixView, Dyn, U1};

use super::exp::{Exponential, Fused, Plain};

/// A column-major matrix inside a slice: entry (i, j) at `data[j * stride + i]`.
#[derive(Debug, Clone, Copy)]
pub struct ColMajor<'a> {
    /// The entries, from (0, 0) on.
    pub data: &'a [f64],
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Distance between the starts of two columns (at least `rows`).
    pub stride: usize,
}

impl<'a> ColMajor<'a> {
    /// The matrix as a nalgebra view.
    pub fn view(&self) -> DMatrixView<'a, f64> {
        let len = if self.cols == 0 {
            0
        } else {
            (self.cols - 1) * self.stride + self.rows
        };
        DMatrixView::from_slice_with_strides_generic(
            &self.data[..len],
            Dyn(self.rows),
            Dyn(self.cols),
            U1,
            Dyn(self.stride),
        )
    }
}

#[cfg(target_arch = "x86_64")]
pub use pulp::x86::V3 as Fma;

/// The AVX2 + FMA token; no value exists on other architectures.
#[cfg(not(target_arch = "x86_64"))]
#[derive(Debug, Clone, Copy)]
pub enum Fma {}

/// Whether this CPU has AVX2 and FMA (then [`vectorized`] passes the token).
pub fn has_fma() -> bool {
    token().is_some()
}

/// The token, detected once (pulp's detection tests a dozen features on every call).
fn token() -> Option<Fma> {
    #[cfg(target_arch = "x86_64")]
    {
        static TOKEN: std::sync::OnceLock<Option<Fma>> = std::sync::OnceLock::new();
        *TOKEN.get_or_init(Fma::try_new)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        None
    }
}

/// Work that [`vectorized`] runs: `run` must be `#[inline(always)]` (and so must what it calls
/// to be compiled for the wider instructions), since only inlined code takes the features on.
///
/// A trait rather than a closure: a closure is called through a `call_once` shim that the
/// compiler does not inline, so its body would stay baseline code, and intrinsics in it calls.
pub trait Vectorizable {
    /// What the work returns.
    type Output;
    /// Does the work; `fma` is the token when the CPU has AVX2 and FMA.
    fn run(self, fma: Option<Fma>) -> Self::Output;
}

/// Runs `work` compiled for AVX2 and FMA when the CPU has them (passing the token, which
/// [`mat_mul`] takes), else as built. Whatever `run` inlines is compiled for the wider
/// instructions; what it calls without inlining stays baseline code, correct either way.
#[inline(always)]
pub fn vectorized<W: Vectorizable>(work: W) -> W::Output {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = token() {
        return simd.vectorize(WithFma { work, simd });
    }
    work.run(None)
}

/// Work generic over its exponential, which [`vectorized_with_exponential`] runs.
pub trait WithExponential {
    /// What the work returns.
    type Output;
    /// Does the work with the exponential `E`; `#[inline(always)]`, as [`Vectorizable::run`].
    fn run<E: Exponential>(self) -> Self::Output;
}

/// [`vectorized`], with the exponential chosen along with the instructions: [`Fused`] where the
/// CPU has FMA (there `mul_add` is one instruction), [`Plain`] elsewhere.
#[inline(always)]
pub fn vectorized_with_exponential<W: WithExponential>(work: W) -> W::Output {
    struct Choose<W>(W);
    impl<W: WithExponential> Vectorizable for Choose<W> {
        type Output = W::Output;
        #[inline(always)]
        fn run(self, fma: Option<Fma>) -> W::Output {
            match fma {
                Some(_) => self.0.run::<Fused>(),
                None => self.0.run::<Plain>(),
            }
        }
    }
    vectorized(Choose(work))
}

#[cfg(target_arch = "x86_64")]
struct WithFma<W> {
    work: W,
    simd: Fma,
}

#[cfg(target_arch = "x86_64")]
impl<W: Vectorizable> pulp::NullaryFnOnce for WithFma<W> {
    type Output = W::Output;

    #[inline(always)]
    fn call(self) -> W::Output {
        self.work.run(Some(self.simd))
    }
}

/// How the entries of a product are rounded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rounding {
    /// matrixmultiply's on a CPU with FMA: each entry a chain of fused multiply-adds from zero
    /// over blocks of 256 along the inner index, the blocks' sums added in order.
    Fused,
    /// nalgebra's own, column by column: each product rounded, then added to the sum so far.
    Unfused,
}

impl Rounding {
    /// The rounding of nalgebra's product of an `m × k` by a `k × n` matrix: it hands the
    /// product to matrixmultiply when every dimension exceeds 5 (`SMALL_DIM`).
    pub fn of_nalgebra(m: usize, k: usize, n: usize) -> Self {
        const SMALL_DIM: usize = 5;
        if m > SMALL_DIM && k > SMALL_DIM && n > SMALL_DIM {
            Self::Fused
        } else {
            Self::Unfused
        }
    }
}

/// From this many rows on, a fused product of more than five columns goes to matrixmultiply:
/// the kernel here streams `a` once per six columns, from memory once `a` outgrows the caches
/// (at N = 1000, 2–3 GFMA/s against matrixmultiply's 4–13). Below, `a` stays in the caches and
/// matrixmultiply's copy of it into packed panels on every call costs more than it saves: in
/// the mode search at N = 100 that copy took two thirds of the time of its kernel, and with
/// this kernel at any number of columns an ask takes 3–7 % less (single-thread task-clock;
/// before, 24 columns or more went to matrixmultiply).
const MATRIXMULTIPLY_ROWS_FROM: usize = 256;

/// `a · b`, every entry rounded as `rounding` says.
///
/// With [`Rounding::of_nalgebra`] of its shape the result is nalgebra's `a * b`, bit for bit;
/// a caller that splits a product into groups of columns (over threads, say) passes the
/// rounding of the whole product, and with the FMA token the parts are then exactly the whole's
/// columns (`Rounding::Fused` is matrixmultiply's rounding on a CPU with FMA; without the token
/// only a product whose rounding is nalgebra's for its shape should be asked for, since the
/// fallback for the other computes every fused multiply-add in software). With the token the
/// products with an `a` of fewer than 256 rows (and those of at most five columns) are computed
/// here, four lanes wide with the accumulators in registers and without matrixmultiply's copy
/// of `a` into packed panels on every call (for the mode search's batches that copy cost more
/// than the arithmetic).
pub fn mat_mul(
    simd: Option<Fma>,
    a: ColMajor<'_>,
    b: &DMatrix<f64>,
    rounding: Rounding,
) -> DMatrix<f64> {
    assert_eq!(a.cols, b.nrows(), "mat_mul: inner dimensions");
    let n = b.ncols();
    let nalgebra = Rounding::of_nalgebra(a.rows, a.cols, n);
    let large = a.rows >= MATRIXMULTIPLY_ROWS_FROM;
    if rounding == nalgebra && (simd.is_none() || rounding == Rounding::Fused && large) {
        return a.view() * b;
    }
    match simd {
        #[cfg(target_arch = "x86_64")]
        Some(simd) => fma::mat_mul(simd, a, b, rounding),
        _ => mat_mul_scalar(a, b, rounding),
    }
}

/// [`mat_mul`] with the rows of `a` divided over the threads, for a product of a few columns
/// with a large `a`: divided by columns, every thread would stream all of `a` from memory. Each
/// entry is computed by one thread exactly as [`mat_mul`] computes it.
pub fn mat_mul_by_rows(
    simd: Option<Fma>,
    a: ColMajor<'_>,
    b: &DMatrix<f64>,
    rounding: Rounding,
) -> DMatrix<f64> {
    use rayon::prelude::*;
    /// The fewest rows a thread takes.
    const MIN_ROWS: usize = 64;
    let parts = rayon::current_num_threads().min(a.rows / MIN_ROWS);
    if parts <= 1 || simd.is_none() {
        return mat_mul(simd, a, b, rounding);
    }
    let per_part = a.rows.div_ceil(parts);
    let blocks: Vec<DMatrix<f64>> = (0..parts)
        .into_par_iter()
        .map(|p| {
            let r0 = p * per_part;
            let rows = per_part.min(a.rows - r0);
            let block = ColMajor {
                data: &a.data[r0..],
                rows,
                ..a
            };
            mat_mul(simd, block, b, rounding)
        })
        .collect();
    let mut out = DMatrix::zeros(a.rows, b.ncols());
    for (p, block) in blocks.iter().enumerate() {
        out.view_mut((p * per_part, 0), block.shape())
            .copy_from(block);
    }
    out
}

/// [`mat_mul`] one entry at a time: the reference the kernels are tested against, and the path
/// without the FMA token for a rounding that nalgebra would not choose for the shape.
pub fn mat_mul_scalar(a: ColMajor<'_>, b: &DMatrix<f64>, rounding: Rounding) -> DMatrix<f64> {
    let (m, k) = (a.rows, a.cols);
    DMatrix::from_fn(m, b.ncols(), |i, p| {
        let bp = b.column(p);
        let aij = |j: usize| a.data[j * a.stride + i];
        match rounding {
            Rounding::Fused => {
                let mut c = 0.0;
                for c0 in (0..k).step_by(KC) {
                    let mut acc = 0.0;
                    for j in c0..(c0 + KC).min(k) {
                        acc = f64::mul_add(aij(j), bp[j], acc);
                    }
                    c = if c0 == 0 { acc } else { c + acc };
                }
                c
            }
            Rounding::Unfused => {
                let mut acc = if k == 0 { 0.0 } else { aij(0) * bp[0] };
                for j in 1..k {
                    acc += aij(j) * bp[j];
                }
                acc
            }
        }
    })
}

/// matrixmultiply's block length along the inner dimension (`D_KC`).
const KC: usize = 256;

#[cfg(target_arch = "x86_64")]
mod fma {
    use super::{ColMajor, Fma, KC, Rounding};
    use nalgebra::DMatrix;
    use pulp::{Simd, f64x4};

    pub fn mat_mul(
        simd: Fma,
        a: ColMajor<'_>,
        b: &DMatrix<f64>,
        rounding: Rounding,
    ) -> DMatrix<f64> {
        let (m, k, n) = (a.rows, a.cols, b.ncols());
        let mut out = DMatrix::zeros(m, n);
        if m == 0 || n == 0 || k == 0 {
            return out;
        }
        simd.vectorize(Kernel {
            simd,
            fused: rounding == Rounding::Fused,
            a: &a.data[..(k - 1) * a.stride + m],
            stride: a.stride,
            m,
            k,
            n,
            b: b.as_slice(),
            o: out.as_mut_slice(),
        });
        out
    }

    /// The product's loop, a struct so that it inlines into pulp's AVX2 + FMA function (see
    /// [`super::Vectorizable`]).
    struct Kernel<'a> {
        simd: Fma,
        fused: bool,
        a: &'a [f64],
        stride: usize,
        m: usize,
        k: usize,
        n: usize,
        b: &'a [f64],
        o: &'a mut [f64],
    }

    impl pulp::NullaryFnOnce for Kernel<'_> {
        type Output = ();

        #[inline(always)]
        fn call(self) {
            let Kernel {
                simd,
                fused,
                a,
                stride,
                m,
                k,
                n,
                b,
                o,
            } = self;
            // Up to six result columns at a time; eight or more accumulators (4H rows by P
            // columns) hide the latency of the adds, and at most twelve leave registers for the
            // loads: a lone column with eight (32 rows) spilled to the stack and ran at 1.3
            // GFMA/s against 4.6 with four, and six columns stream `a` a third less often than
            // four (100 × 100 times 6 to 100 columns: 11–13 GFMA/s against 8–12).
            let mut j0 = 0;
            while j0 < n {
                let p = (n - j0).min(6);
                let bs = &b[j0 * k..(j0 + p) * k];
                let os = &mut o[j0 * m..(j0 + p) * m];
                let g = Group {
                    simd,
                    fused,
                    a,
                    stride,
                    m,
                    k,
                    b: bs,
                };
                match p {
                    6 => g.columns::<6, 2>(os),
                    5 => g.columns::<5, 2>(os),
                    4 => g.columns::<4, 2>(os),
                    3 => g.columns::<3, 3>(os),
                    2 => g.columns::<2, 4>(os),
                    _ => g.columns::<1, 4>(os),
                }
                j0 += p;
            }
        }
    }

    /// `a` times a group of columns of `b`.
    struct Group<'a> {
        simd: Fma,
        fused: bool,
        a: &'a [f64],
        stride: usize,
        m: usize,
        k: usize,
        b: &'a [f64],
    }

    impl Group<'_> {
        /// `P` result columns: rows in blocks of 4H, then 4, then one at a time.
        #[inline(always)]
        fn columns<const P: usize, const H: usize>(&self, o: &mut [f64]) {
            let mut r = 0;
            while r + 4 * H <= self.m {
                self.rows::<P, H>(r, o);
                r += 4 * H;
            }
            while r + 4 <= self.m {
                self.rows::<P, 1>(r, o);
                r += 4;
            }
            let (a, k, m, stride) = (self.a, self.k, self.m, self.stride);
            for row in r..m {
                for p in 0..P {
                    let bp = &self.b[p * k..(p + 1) * k];
                    o[p * m + row] = if self.fused {
                        let mut c = 0.0;
                        for c0 in (0..k).step_by(KC) {
                            let mut acc = 0.0;
                            for j in c0..(c0 + KC).min(k) {
                                acc = f64::mul_add(a[j * stride + row], bp[j], acc);
                            }
                            c = if c0 == 0 { acc } else { c + acc };
                        }
                        c
                    } else {
                        let mut acc = a[row] * bp[0];
                        for (j, &bj) in bp.iter().enumerate().skip(1) {
                            acc += a[j * stride + row] * bj;
                        }
                        acc
                    };
                }
            }
        }

        /// Rows `r .. r + 4H` of `a`'s column `j`, four to a register. A method rather than a
        /// closure: a closure that the compiler leaves out of line (it did in the six-column
        /// kernel) is compiled without AVX2 and hands its registers back through memory.
        #[inline(always)]
        fn column<const H: usize>(&self, j: usize, r: usize) -> [f64x4; H] {
            let c = &self.a[j * self.stride + r..][..4 * H];
            std::array::from_fn(|h| {
                let v: [f64; 4] = c[4 * h..4 * h + 4].try_into().expect("four entries");
                pulp::cast(v)
            })
        }

        /// Rows `r .. r + 4H` of `P` result columns, the accumulators in registers.
        #[inline(always)]
        // `j` indexes `a`'s columns and every `b` column of the group alike.
        #[allow(clippy::needless_range_loop)]
        fn rows<const P: usize, const H: usize>(&self, r: usize, o: &mut [f64]) {
            let (simd, k, m) = (self.simd, self.k, self.m);
            let mut bp: [&[f64]; P] = [&[]; P];
            for (p, bp) in bp.iter_mut().enumerate() {
                *bp = &self.b[p * k..(p + 1) * k];
            }
            let zero = simd.splat_f64s(0.0);
            let mut c = [[zero; H]; P];
            if self.fused {
                // acc = fma(aⱼ, bⱼ, acc) from zero within each block, c = c + acc after it.
                for c0 in (0..k).step_by(KC) {
                    let mut acc = [[zero; H]; P];
                    for j in c0..(c0 + KC).min(k) {
                        let aj = self.column::<H>(j, r);
                        for p in 0..P {
                            let bj = simd.splat_f64s(bp[p][j]);
                            for h in 0..H {
                                acc[p][h] = simd.mul_add_f64s(aj[h], bj, acc[p][h]);
                            }
                        }
                    }
                    for p in 0..P {
                        for h in 0..H {
                            c[p][h] = if c0 == 0 {
                                acc[p][h]
                            } else {
                                simd.add_f64s(c[p][h], acc[p][h])
                            };
                        }
                    }
                }
            } else {
                // y = a₀ b₀, then y = aⱼ bⱼ + y.
                let a0 = self.column::<H>(0, r);
                for p in 0..P {
                    let b0 = simd.splat_f64s(bp[p][0]);
                    for h in 0..H {
                        c[p][h] = simd.mul_f64s(a0[h], b0);
                    }
                }
                for j in 1..k {
                    let aj = self.column::<H>(j, r);
                    for p in 0..P {
                        let bj = simd.splat_f64s(bp[p][j]);
                        for h in 0..H {
                            c[p][h] = simd.add_f64s(simd.mul_f64s(aj[h], bj), c[p][h]);
                        }
                    }
                }
            }
            for p in 0..P {
                for h in 0..H {
                    let v: [f64; 4] = pulp::cast(c[p][h]);
                    o[p * m + r + 4 * h..][..4].copy_from_slice(&v);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn cpu_fma() -> Option<Fma> {
        struct Token;
        impl Vectorizable for Token {
            type Output = Option<Fma>;
            #[inline(always)]
            fn run(self, fma: Option<Fma>) -> Option<Fma> {
                fma
            }
        }
        vectorized(Token)
    }

    /// A `rows × cols` matrix inside a larger one (as the GP's precision matrix is), with
    /// its buffer.
    fn random(rng: &mut impl Rng, rows: usize, cols: usize) -> DMatrix<f64> {
        DMatrix::from_fn(rows + 3, cols, |_, _| rng.random_range(-1.0..1.0))
    }

    fn columns(m: &DMatrix<f64>, rows: usize) -> ColMajor<'_> {
        ColMajor {
            data: m.as_slice(),
            rows,
            cols: m.ncols(),
            stride: m.nrows(),
        }
    }

    fn same_bits(x: &DMatrix<f64>, y: &DMatrix<f64>) -> bool {
        x.shape() == y.shape()
            && x.iter()
                .zip(y.iter())
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }

    /// Shapes through both of nalgebra's paths, every row and column remainder of the kernels,
    /// and more than one block of 256 along the inner dimension.
    const SHAPES: [(usize, usize, usize); 13] = [
        (1, 1, 1),
        (3, 7, 2),
        (6, 6, 6),
        (7, 9, 5),
        (100, 100, 1),
        (100, 100, 5),
        (100, 100, 6),
        (100, 100, 8),
        (101, 101, 13),
        (37, 300, 9),
        (523, 523, 4),
        (600, 600, 7),
        (64, 64, 40),
    ];

    fn right_factor(rng: &mut impl Rng, k: usize, n: usize) -> DMatrix<f64> {
        // Exact zeros too, as far-away kernel values underflow to.
        DMatrix::from_fn(k, n, |i, _| {
            if i % 11 == 3 {
                0.0
            } else {
                rng.random_range(-1.0..1.0)
            }
        })
    }

    /// A shape `(m, k, n)` with its two factors, the left one inside a larger buffer.
    type Case = ((usize, usize, usize), DMatrix<f64>, DMatrix<f64>);

    /// Every shape of [`SHAPES`] with its factors.
    fn cases(seed: u64) -> Vec<Case> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        SHAPES
            .iter()
            .map(|&(m, k, n)| {
                (
                    (m, k, n),
                    random(&mut rng, m, k),
                    right_factor(&mut rng, k, n),
                )
            })
            .collect()
    }

    #[test]
    fn mat_mul_rounds_exactly_as_nalgebra_does() {
        for ((m, k, n), big, b) in cases(7) {
            let theirs = big.view((0, 0), (m, k)) * &b;
            let rounding = Rounding::of_nalgebra(m, k, n);
            for simd in [cpu_fma(), None] {
                let ours = mat_mul(simd, columns(&big, m), &b, rounding);
                assert!(
                    same_bits(&ours, &theirs),
                    "{m} × {k} times {k} × {n}, {simd:?}"
                );
            }
            if cpu_fma().is_some() || rounding == Rounding::Unfused {
                // On a CPU without FMA matrixmultiply does not fuse, and the reference does.
                let reference = mat_mul_scalar(columns(&big, m), &b, rounding);
                assert!(same_bits(&reference, &theirs), "reference, {m} × {k} × {n}");
            }
        }
    }

    #[test]
    fn a_product_divided_by_rows_equals_the_whole() {
        for ((m, k, n), big, b) in cases(9) {
            for rounding in [Rounding::Fused, Rounding::Unfused] {
                let whole = mat_mul(cpu_fma(), columns(&big, m), &b, rounding);
                let by_rows = mat_mul_by_rows(cpu_fma(), columns(&big, m), &b, rounding);
                assert!(same_bits(&whole, &by_rows), "{m} × {k} × {n}, {rounding:?}");
            }
        }
    }

    #[test]
    fn a_product_split_into_groups_of_columns_rounds_as_the_whole() {
        for ((m, k, n), big, b) in cases(8) {
            let rounding = Rounding::of_nalgebra(m, k, n);
            let whole = mat_mul(cpu_fma(), columns(&big, m), &b, rounding);
            for group in [1, 2, 3, 5] {
                for j0 in (0..n).step_by(group) {
                    let cols = group.min(n - j0);
                    let part = b.columns(j0, cols).into_owned();
                    let ours = mat_mul(cpu_fma(), columns(&big, m), &part, rounding);
                    assert!(
                        same_bits(&ours, &whole.columns(j0, cols).into_owned()),
                        "{m} × {k} × {n}, columns {j0}.. in groups of {group}"
                    );
                }
            }
        }
    }
}
