// Normal elastic sub-model: Hertz (LAMMPS gran/hertz/history, PHYSICS.md §1). The normal force
// is p (normal_elastic + normal_damping) along n, p = sqrt(R_eff xi) the Hertz factor.

fn hertz_factor(r_eff: f32, xi: f32) -> f32 {
    return sqrt(r_eff * xi);
}

// Elastic part of the normal force per Hertz factor (N/m^(1/2)... times p gives N).
fn normal_elastic(pp: PairParams, xi: f32) -> f32 {
    return pp.k_n * xi;
}

// Elastic energy stored in a Hertz contact: U = (2/5) k_n sqrt(R_eff) xi^(5/2) (J).
fn hertz_energy(pp: PairParams, xi: f32, p: f32) -> f32 {
    return 0.4 * pp.k_n * p * xi * xi;
}
