//! A branch-free `exp` for slices of non-positive arguments, which the compiler vectorises: the
//! kernel values of every evaluation are N exponentials, a large share of a search's work.
//!
//! Cody–Waite reduction `x = n ln 2 + r` with |r| ≤ ½ ln 2, a degree-13 Taylor polynomial for
//! e^r (truncation below 2e-17 relative), and 2^n built from the exponent bits. Arguments below
//! −708 (results under 3e-308, where 2^n would leave the normal range) give 0. The error is at
//! most a few units in the last place (the test pins 4 ulp against `f64::exp`).

/// 1.5 · 2^52: adding and subtracting it rounds a double of magnitude below 2^51 to an integer,
/// and leaves that integer in the low bits of the sum.
const ROUND: f64 = 6_755_399_441_055_744.0;
const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// ln 2 split into a head with trailing zero bits (so n · LN2_HI is exact) and the rest.
const LN2_HI: f64 = 6.931_471_803_691_238e-1;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
/// Below this the result is flushed to 0.
const LOWEST: f64 = -708.0;

/// e^x for one x ≤ 0, as the slice version computes it.
#[inline(always)]
pub fn exp_nonpositive(x: f64) -> f64 {
    let xc = x.max(LOWEST);
    let t = xc * LOG2_E + ROUND;
    let n = t - ROUND;
    let r = (xc - n * LN2_HI) - n * LN2_LO;
    // Horner: Σ_{k ≤ 13} r^k / k!.
    let c = &INVERSE_FACTORIALS;
    let mut p = c[13];
    p = p * r + c[12];
    p = p * r + c[11];
    p = p * r + c[10];
    p = p * r + c[9];
    p = p * r + c[8];
    p = p * r + c[7];
    p = p * r + c[6];
    p = p * r + c[5];
    p = p * r + c[4];
    p = p * r + c[3];
    p = p * r + c[2];
    p = p * r + c[1];
    p = p * r + c[0];
    times_two_to_the(p, t, x)
}

/// 1/k! for k ≤ 13, the Taylor coefficients of e^r: each the correctly rounded quotient of 1 by
/// an exact k! (13! < 2^53), evaluated at compile time.
const INVERSE_FACTORIALS: [f64; 14] = {
    let mut c = [1.0; 14];
    let mut factorial = 1.0;
    let mut k = 1;
    while k < 14 {
        factorial *= k as f64;
        c[k] = 1.0 / factorial;
        k += 1;
    }
    c
};

/// `p · 2^n` for the integer n that `t` (n + ROUND) holds in its low bits; 0 where the argument
/// `x` lies below LOWEST.
#[inline(always)]
fn times_two_to_the(p: f64, t: f64, x: f64) -> f64 {
    // n + 1023 shifted into the exponent field is 2^n.
    let n_bits = t.to_bits().wrapping_sub(ROUND.to_bits());
    let scale = f64::from_bits(n_bits.wrapping_add(1023) << 52);
    let y = p * scale;
    if x < LOWEST { 0.0 } else { y }
}

/// e^x for one x ≤ 0 with fused multiply-adds, for code that runs where the CPU has FMA
/// (inside [`simd::vectorized`](super::simd::vectorized) with the token; elsewhere `mul_add`
/// is a library call). The same reduction and polynomial as [`exp_nonpositive`], evaluated by
/// Estrin's scheme: its longest chain is four multiply-adds after r⁸ instead of Horner's
/// thirteen, so that the exponentials of neighbouring terms overlap in the pipeline. It rounds
/// differently from [`exp_nonpositive`], within the same few ulp of `f64::exp`.
#[inline(always)]
pub fn exp_nonpositive_fused(x: f64) -> f64 {
    let xc = x.max(LOWEST);
    let t = xc.mul_add(LOG2_E, ROUND);
    let n = t - ROUND;
    let r = (-n).mul_add(LN2_LO, (-n).mul_add(LN2_HI, xc));
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let c = &INVERSE_FACTORIALS;
    let p01 = r.mul_add(c[1], c[0]);
    let p23 = r.mul_add(c[3], c[2]);
    let p45 = r.mul_add(c[5], c[4]);
    let p67 = r.mul_add(c[7], c[6]);
    let p89 = r.mul_add(c[9], c[8]);
    let p1011 = r.mul_add(c[11], c[10]);
    let p1213 = r.mul_add(c[13], c[12]);
    let q0 = r2.mul_add(p23, p01);
    let q1 = r2.mul_add(p67, p45);
    let q2 = r2.mul_add(p1011, p89);
    let s0 = r4.mul_add(q1, q0);
    let s1 = r4.mul_add(p1213, q2);
    let p = r8.mul_add(s1, s0);
    times_two_to_the(p, t, x)
}

/// Which exponential a generic sum uses: [`Plain`] everywhere, [`Fused`] only where the CPU has
/// FMA (see [`exp_nonpositive_fused`]), as
/// [`simd::vectorized_with_exponential`](super::simd::vectorized_with_exponential) chooses.
pub trait Exponential {
    /// e^x for x ≤ 0.
    fn exp(x: f64) -> f64;
}

/// [`exp_nonpositive`].
#[derive(Debug, Clone, Copy)]
pub struct Plain;

/// [`exp_nonpositive_fused`].
#[derive(Debug, Clone, Copy)]
pub struct Fused;

impl Exponential for Plain {
    #[inline(always)]
    fn exp(x: f64) -> f64 {
        exp_nonpositive(x)
    }
}

impl Exponential for Fused {
    #[inline(always)]
    fn exp(x: f64) -> f64 {
        exp_nonpositive_fused(x)
    }
}

/// `out[j] = scale · e^(−½ q[j])` for squared distances `q[j] ≥ 0` (kernel values), with the
/// exponential `E` ([`Fused`] only where `mul_add` is an instruction: inside
/// [`super::simd::vectorized`] on a CPU with FMA).
#[inline(always)]
pub fn kernel_values<E: Exponential>(q: &[f64], scale: f64, out: &mut [f64]) {
    for (o, &v) in out.iter_mut().zip(q) {
        *o = scale * E::exp(-0.5 * v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn matches_the_standard_exp_within_four_ulp() {
        let mut worst = 0;
        for i in 0..=2_000_000 {
            let x = -708.0 * (i as f64 / 2_000_000.0).powi(2);
            let (a, b) = (exp_nonpositive(x), x.exp());
            worst = worst.max(ulps(a, b));
        }
        assert!(worst <= 4, "worst error {worst} ulp");
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-709.0), 0.0);
        assert_eq!(exp_nonpositive(f64::NEG_INFINITY), 0.0);
        let q = [0.0, 1.0, 4.0, 2000.0];
        let mut out = [0.0; 4];
        for values in [kernel_values::<Plain>, kernel_values::<Fused>] {
            values(&q, 0.5625, &mut out);
            for (o, v) in out.iter().zip(q) {
                assert!(ulps(*o, 0.5625 * (-0.5 * v).exp()) <= 4);
            }
        }
    }

    #[test]
    fn the_fused_exp_matches_the_standard_exp_within_four_ulp() {
        let mut worst = 0;
        let mut differs = 0;
        for i in 0..=200_000 {
            let x = -708.0 * (i as f64 / 200_000.0).powi(2);
            let fused = exp_nonpositive_fused(x);
            worst = worst.max(ulps(fused, x.exp()));
            differs += usize::from(fused != exp_nonpositive(x));
        }
        assert!(worst <= 4, "worst error {worst} ulp");
        // Estrin's order rounds differently from Horner's: the two are not the same function.
        assert!(differs > 0);
        assert_eq!(exp_nonpositive_fused(0.0), 1.0);
        assert_eq!(exp_nonpositive_fused(-709.0), 0.0);
        assert_eq!(exp_nonpositive_fused(f64::NEG_INFINITY), 0.0);
    }

    #[test]
    fn the_split_of_ln2_is_exact_and_complete() {
        // n · LN2_HI is exact: LN2_HI has at least 11 trailing zero bits in its mantissa.
        assert_eq!(LN2_HI.to_bits() & 0x7ff, 0);
        let residual = (LN2_HI - std::f64::consts::LN_2) + LN2_LO;
        assert!(residual.abs() < 1e-16, "{residual:e}");
    }
}
