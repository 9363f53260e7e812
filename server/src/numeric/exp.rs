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
    let mut p = 1.0 / 6_227_020_800.0;
    p = p * r + 1.0 / 479_001_600.0;
    p = p * r + 1.0 / 39_916_800.0;
    p = p * r + 1.0 / 3_628_800.0;
    p = p * r + 1.0 / 362_880.0;
    p = p * r + 1.0 / 40_320.0;
    p = p * r + 1.0 / 5_040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    // The integer n sits in the low bits of t; n + 1023 shifted into the exponent field is 2^n.
    let n_bits = t.to_bits().wrapping_sub(ROUND.to_bits());
    let scale = f64::from_bits(n_bits.wrapping_add(1023) << 52);
    let y = p * scale;
    if x < LOWEST { 0.0 } else { y }
}

/// `out[j] = scale · e^(−½ q[j])` for squared distances `q[j] ≥ 0` (kernel values).
#[inline]
pub fn kernel_values(q: &[f64], scale: f64, out: &mut [f64]) {
    for (o, &v) in out.iter_mut().zip(q) {
        *o = scale * exp_nonpositive(-0.5 * v);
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
        kernel_values(&q, 0.5625, &mut out);
        for (o, v) in out.iter().zip(q) {
            assert!(ulps(*o, 0.5625 * (-0.5 * v).exp()) <= 4);
        }
    }

    #[test]
    fn the_split_of_ln2_is_exact_and_complete() {
        // n · LN2_HI is exact: LN2_HI has at least 11 trailing zero bits in its mantissa.
        assert_eq!(LN2_HI.to_bits() & 0x7ff, 0);
        let residual = (LN2_HI - std::f64::consts::LN_2) + LN2_LO;
        assert!(residual.abs() < 1e-16, "{residual:e}");
    }
}
