//! An exponential of non-positive arguments in plain arithmetic (no table, no branch, no call),
//! so that the compiler can inline it into the detractor sums and run it on several lanes.
//!
//! `exp(x) = 2^k · e^r` with `k = round(x / ln 2)` and `|r| ≤ ln 2 / 2`; `k ln 2` is subtracted in
//! two parts (Cody and Waite, the split of fdlibm's `e_exp.c`) and `e^r` is its Taylor series to
//! degree 11, whose remainder `(ln 2 / 2)¹² / 12!` is 6e-15 relative: some thirty ulps, far inside
//! what the detractor sums promise (1e-12 of a field's peak; a test checks 2e-14 against
//! `f64::exp`). Arguments below −708 are clamped there: their exponential is
//! below 3.4e-308 either way, and 2^k must stay a normal number.

/// ln 2 split so that `k · LN2_HI` is exact for |k| < 2^11 (fdlibm's `ln2HI`, `0x3fe62e42fee00000`).
const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
/// The rest of ln 2 (fdlibm's `ln2LO`, `0x3dea39ef35793c76`).
const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
/// 1.5 · 2^52: adding it rounds a number of magnitude below 2^51 to an integer held in the low
/// bits of the sum's mantissa.
const ROUNDER: f64 = 6_755_399_441_055_744.0;
/// Below this argument the result is the exponential of the bound (2^k stays normal).
const LOWEST: f64 = -708.0;

/// 1/n! for n = 0..=11, the Taylor coefficients of e^r.
const INVERSE_FACTORIALS: [f64; 12] = {
    let mut c = [1.0; 12];
    let mut n = 1;
    while n < 12 {
        c[n] = c[n - 1] / n as f64;
        n += 1;
    }
    c
};

/// e^x for x ≤ 0 (and x slightly above 0), within 2e-14 of [`f64::exp`]; arguments below
/// −708 give e^−708.
#[inline(always)]
pub fn exp_nonpositive(x: f64) -> f64 {
    // A select rather than f64::max, which must also handle NaN and keeps the lanes apart.
    let x = if x < LOWEST { LOWEST } else { x };
    let shifted = x * std::f64::consts::LOG2_E + ROUNDER;
    let k = shifted - ROUNDER;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let c = &INVERSE_FACTORIALS;
    let mut p = c[11];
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
    // The low bits of `shifted` hold k (two's complement); k + 1023 in the exponent field is 2^k.
    // Only the low 12 bits of the sum survive the shift, and k + 1023 lies in [2, 1024] here.
    let two_to_k = f64::from_bits(shifted.to_bits().wrapping_add(1023) << 52);
    p * two_to_k
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_nonpositive_is_within_2e14_of_the_library_exp() {
        let mut worst: f64 = 0.0;
        let n = 200_000;
        for i in 0..=n {
            // Dense near zero, where the detractor weights live, and out to the clamp.
            let s = i as f64 / n as f64;
            for x in [-708.0 * s * s, -30.0 * s, -1e-3 * s] {
                let exact = x.exp();
                worst = worst.max(((exp_nonpositive(x) - exact) / exact).abs());
            }
        }
        assert!(worst < 2e-14, "worst relative error {worst:e}");
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert!(exp_nonpositive(-1e6) < 3.4e-308 && exp_nonpositive(-1e6) > 0.0);
    }

    #[test]
    fn the_split_of_ln2_is_exact_and_complete() {
        // k · LN2_HI exact: LN2_HI has at least 11 trailing zero bits in its mantissa.
        assert_eq!(LN2_HI.to_bits() & 0x7ff, 0);
        let residual = (LN2_HI - std::f64::consts::LN_2) + LN2_LO;
        assert!(residual.abs() < 1e-16, "{residual:e}");
    }
}
