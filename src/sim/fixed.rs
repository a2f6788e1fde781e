//! Fixed-point positions: an i32 count of units of `unit_m` plus an f32 remainder below half a
//! unit (shaders/integrate.wgsl). A per-step displacement (~1e-8 m) is a few f32 ulps of a
//! coordinate in a 0.1 m container; in this form the step adds it to the small remainder
//! (rounding at ~1e-15 m) and moves whole units into the integer, exactly.

/// The power of two that keeps the largest coordinate of the domain below 2^30 units.
pub fn position_unit(domain_lo: [f64; 3], domain_hi: [f64; 3]) -> f64 {
    let m = domain_lo.iter().chain(&domain_hi).map(|x| x.abs()).fold(1e-6, f64::max);
    2f64.powi((m / (1u64 << 30) as f64).log2().ceil() as i32)
}

/// Splits x into (units, remainder); `compensated = false` keeps everything in the remainder.
pub fn split_position(x: [f64; 3], unit_m: f64, compensated: bool) -> ([i32; 3], [f32; 3]) {
    if !compensated {
        return ([0; 3], x.map(|v| v as f32));
    }
    let q = x.map(|v| (v / unit_m).round());
    ([q[0] as i32, q[1] as i32, q[2] as i32], [0, 1, 2].map(|a| (x[a] - q[a] * unit_m) as f32))
}

/// A scalar as integer units + f32 remainder.
pub fn split_scalar(x: f64, unit: f64) -> (i32, f32) {
    let q = (x / unit).round();
    (q as i32, (x - q * unit) as f32)
}

/// The value of units + remainder.
pub fn join(units: i32, frac: f32, unit: f64) -> f64 {
    units as f64 * unit + frac as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_is_a_power_of_two_covering_the_domain() {
        let u = position_unit([-0.047, -0.047, -0.002], [0.047, 0.047, 0.15]);
        assert_eq!(u.log2().fract(), 0.0);
        assert!(0.15 / u < (1u64 << 30) as f64 && 0.15 / u >= (1u64 << 29) as f64);
    }

    #[test]
    fn split_keeps_the_position_to_a_fraction_of_an_f32_ulp_of_the_remainder() {
        let u = position_unit([-0.1; 3], [0.1; 3]);
        for x in [0.05, -0.0731234567, 1e-9, 0.0999999] {
            let (q, fr) = split_position([x, 0.0, 0.0], u, true);
            assert!(fr[0].abs() as f64 <= 0.5 * u);
            let back = join(q[0], fr[0], u);
            assert!((back - x).abs() <= 0.5 * u * f32::EPSILON as f64, "{x}: {back}");
            // plain f32 loses ~1e-9 m at 0.05 m
            let (q, fr) = split_position([x, 0.0, 0.0], u, false);
            assert_eq!((q[0], fr[0]), (0, x as f32));
        }
        let (i, f) = split_scalar(1.234567, 2f64.powi(-16));
        assert!((join(i, f, 2f64.powi(-16)) - 1.234567).abs() < 1e-12);
    }
}
