// Hertz normal force with viscous damping (LAMMPS gran/hertz/history, PHYSICS.md §1):
//   F_n = p (k_n xi - m_eff gamma_n v_n) n,   p = sqrt(R_eff xi).
// Not clamped to be repulsive, as in LAMMPS. Returns the signed magnitude along n (N).
fn hertz_normal(pp: PairParams, xi: f32, p: f32, m_eff: f32, vn: f32) -> f32 {
    return p * (pp.k_n * xi - m_eff * pp.gamma_n * vn);
}

// Elastic energy stored in a Hertz contact: U = (2/5) k_n sqrt(R_eff) xi^(5/2) (J).
fn hertz_energy(pp: PairParams, xi: f32, p: f32) -> f32 {
    return 0.4 * pp.k_n * p * xi * xi;
}
