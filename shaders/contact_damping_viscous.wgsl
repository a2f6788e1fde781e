// Normal damping sub-model: viscous, proportional to the Hertz factor (LAMMPS gran/hertz/history):
// F_damp = -p m_eff gamma_n v_n, v_n = (v_1 - v_2) . n. Not clamped: the total normal force may
// pull, as in LAMMPS.

// Damping part of the normal force per Hertz factor.
fn normal_damping(pp: PairParams, m_eff: f32, vn: f32) -> f32 {
    return -(m_eff * pp.gamma_n * vn);
}

// Power the normal damping takes out of the contact (W, >= 0).
fn damping_power(pp: PairParams, p: f32, m_eff: f32, vn: f32) -> f32 {
    return p * m_eff * pp.gamma_n * vn * vn;
}
