// Numerics that depend on nothing else (no bindings, no header): a test runs them alone on the
// adapter (tests/hazards.rs). They guard against what a GPU's arithmetic may do that a CPU
// adapter's does not: sqrt that is not correctly rounded, trigonometry good to 2^-11 only,
// comparisons that fast math folds away (../shared/PLATFORM.md, "What a real GPU does
// differently"). Prepended to common.wgsl (src/sim/mod.rs wgsl::COMMON).

// The overlap rsum - dist of a pair found touching by dot(d, d) < rsum^2, never below 0: sqrt
// may round dist to rsum or past it (a GPU's sqrt need not be correctly rounded, e.g.
// 1 / inversesqrt), and sqrt(r_eff xi) of a negative xi would make the force NaN. At 0 the Hertz
// factor, and so the whole contact force, is 0.
fn pair_overlap(rsum: f32, dist: f32) -> f32 {
    return max(rsum - dist, 0.0);
}

// Whether every component is finite, told from its bits (exponent all ones: inf or NaN) rather
// than by comparisons, which a fast-math compiler (Metal's default, which wgpu does not turn off)
// may assume never see a NaN and fold away.
fn finite3(x: vec3<f32>) -> bool {
    let e = bitcast<vec3<u32>>(x) & vec3<u32>(0x7f800000u);
    return all(e != vec3<u32>(0x7f800000u));
}

// (sin, cos) of the angle u * 2^-32 turn + frac_turns (frac_turns: a remainder of a few 2^-32
// turns at most), to about one f32 ulp whatever the driver's sin and cos (WGSL guarantees them
// only to 2^-11 absolute on [-pi, pi], micrometres at a vane's lever arm). The angle is reduced
// exactly, in integer arithmetic, to the nearest quarter turn q and a remainder of at most 1/8
// turn, whose sine and cosine are their Taylor series to x^9 and x^10 (truncation below 2e-9 and
// 2e-10 on |x| <= pi/4, under an f32 ulp). Plain multiplies and adds: the same bits on every
// adapter that rounds them alike (FMA contraction aside).
fn sincos_turns(u: u32, frac_turns: f32) -> vec2<f32> {
    let q = (u + 0x20000000u) >> 30u;                      // nearest quarter turn (wraps: 0..3)
    let rem = bitcast<i32>(u - (q << 30u));               // [-2^29, 2^29) units of 2^-32 turn
    let x = 6.283185307179586 * (f32(rem) * 2.3283064365386963e-10 + frac_turns);   // rad, |x| <= pi/4
    let x2 = x * x;
    let s = x * (1.0 + x2 * (-0.16666666666666666 + x2 * (0.008333333333333333 + x2 * (-1.984126984126984e-4
                + x2 * 2.755731922398589e-6))));
    let c = 1.0 + x2 * (-0.5 + x2 * (0.041666666666666664 + x2 * (-0.001388888888888889 + x2 * (2.48015873015873e-5
                + x2 * -2.755731922398589e-7))));
    // sin(q pi/2 + x), cos(q pi/2 + x)
    let odd = (q & 1u) != 0u;
    let sn = select(s, c, odd);
    let cs = select(c, -s, odd);
    let neg = (q & 2u) != 0u;
    return select(vec2<f32>(sn, cs), vec2<f32>(-sn, -cs), neg);
}
