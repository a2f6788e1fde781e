// The contact model: one composition of the sub-models (normal elastic, normal damping,
// tangential history), used for grain-grain contacts (contact.wgsl) and grain-wall contacts
// (walls.wgsl) alike, as LAMMPS's granular model serves pairs and walls. Its f64 twin is
// src/reference/contact.rs, function for function.

// One contact of body 1 with body 2 (grain-grain: the lower and the higher index; grain-wall:
// the grain and the wall).
struct Contact {
    n: vec3<f32>,        // unit normal from 2 towards 1
    xi: f32,             // overlap (m)
    r_eff: f32,          // m
    m_eff: f32,          // kg
    vr: vec3<f32>,       // v_1 - v_2 at the centres (m/s)
    w_sum: vec3<f32>,    // R_1 w_1 + R_2 w_2 (m/s): rotation's share of the contact point's velocity
}

struct ContactForce {
    f: vec3<f32>,        // force on 1, normal + tangential (N)
    ft: vec3<f32>,       // its tangential part (N)
    energy_j: f32,       // elastic energy of the contact (J)
    p_damp_n_w: f32,     // power lost to normal damping (W)
    p_tangential_w: f32, // power lost to the tangential force (W)
    sliding: bool,       // at the Coulomb limit
}

// *s is the contact's tangential history (seen from 1); `update` advances it (false while
// priming forces).
fn contact_force(pp: PairParams, c: Contact, s: ptr<function, vec3<f32>>, update: bool) -> ContactForce {
    let p = hertz_factor(c.r_eff, c.xi);
    let vn = dot(c.vr, c.n);
    let fn_mag = p * (normal_elastic(pp, c.xi) + normal_damping(pp, c.m_eff, vn));
    var out = ContactForce(fn_mag * c.n, vec3<f32>(0.0), hertz_energy(pp, c.xi, p),
                           damping_power(pp, p, c.m_eff, vn), 0.0, false);
    if (FRICTION) {
        var vt = c.vr - vn * c.n;
        if (ROTATION) { vt = vt - cross(c.w_sum, c.n); }
        var slide = false;
        out.ft = tangential_history(pp, p, c.m_eff, abs(fn_mag), vt, c.n, s, update, &slide);
        out.f = out.f + out.ft;
        out.p_tangential_w = tangential_power(out.ft, vt);
        out.sliding = slide;
    }
    return out;
}

// The contact's energy terms over one step (J), in the layout of `work`: power put in by the
// other body (a moving wall), normal damping, tangential force, of which Coulomb sliding.
fn energy_terms(cf: ContactForce, p_in_w: f32) -> vec4<f32> {
    return sim.dt_s * vec4<f32>(p_in_w, cf.p_damp_n_w, cf.p_tangential_w, select(0.0, cf.p_tangential_w, cf.sliding));
}
