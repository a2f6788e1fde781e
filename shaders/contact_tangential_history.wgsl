// Tangential sub-model: spring with history and Coulomb limit (LAMMPS gran/hertz/history,
// PHYSICS.md §1). s (m) is the shear displacement of the contact; the order of operations is
// LAMMPS's:
//   s += v_t dt;  |s| taken here;  s -= (s.n) n;  F_t = -p (k_t s + m_eff gamma_t v_t);
//   if |F_t| > mu |F_n|: s rescaled so that the spring + damper give exactly mu |F_n|
//   (F_t = 0 when |s| was zero).
// fn_abs is |F_n| including damping. Returns F_t (N) on the first body of the contact; updates
// *s and sets *sliding when the Coulomb limit was reached.
fn tangential_history(pp: PairParams, p: f32, m_eff: f32, fn_abs: f32, vt: vec3<f32>,
                      n: vec3<f32>, s: ptr<function, vec3<f32>>, update: bool,
                      sliding: ptr<function, bool>) -> vec3<f32> {
    var sh = *s;
    if (update) { sh = sh + vt * sim.dt_s; }
    let shrmag = length(sh);
    if (update) { sh = sh - dot(sh, n) * n; }
    let damp = m_eff * pp.gamma_t;
    var ft = -p * (pp.k_t * sh + damp * vt);
    let fs = length(ft);
    let fmax = pp.mu * fn_abs;
    let slide = fs > fmax;
    *sliding = slide;
    // the Coulomb limit by selects, not branches (on a SIMD adapter a branch runs under the mask
    // anyway): where a lane does not slide, its ratio (inf or NaN when fs = 0) is not taken
    let ratio = fmax / fs;
    let c = damp / pp.k_t;
    let rescale = slide & (shrmag != 0.0);
    if (update) { sh = select(sh, ratio * (sh + c * vt) - c * vt, rescale); }
    ft = select(ft, select(vec3<f32>(0.0), ft * ratio, rescale), slide);
    *s = sh;
    return ft;
}

// Power the tangential force takes out of the contact (W): damping, spring and sliding together.
fn tangential_power(ft: vec3<f32>, vt: vec3<f32>) -> f32 {
    return -dot(ft, vt);
}
