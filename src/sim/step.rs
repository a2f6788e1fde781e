//! The step as one list of passes: the encoder records it, `Simulation::step_plan` reports it,
//! and the docs are written from it.
//!
//! One step moves the state from time level n to n + 1 (LAMMPS fix nve/sphere order):
//!   rigid.body_first_half      half-kick and move each body (scenes with bodies)
//!   integrate.first_half       half-kick and drift each grain; place members; flag a rebuild
//!   neighbor.grid_bin          bin the grains if a rebuild is due (else returns at once)
//!   neighbor.build             [indirect: empty unless rebuilding] sorted lists, history merge
//!   neighbor.commit            [indirect] the new lists replace the old
//!   contact.pair_forces        grain-grain contacts, then the walls, per grain
//!   rigid.body_reduce          members' forces reduced per body, its second half-kick
//!   integrate.second_half      second half-kick of each grain; members' velocities
//! and, on sample steps, observe.reduce. The host never reads the state inside this loop.

/// One labelled pass of the step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    BodyFirstHalf,
    FirstHalf,
    GridBin,
    Build,
    Commit,
    PairForces,
    BodyReduce,
    SecondHalf,
}

impl Pass {
    pub fn label(self) -> &'static str {
        match self {
            Pass::BodyFirstHalf => "rigid.body_first_half",
            Pass::FirstHalf => "integrate.first_half",
            Pass::GridBin => "neighbor.grid_bin",
            Pass::Build => "neighbor.build",
            Pass::Commit => "neighbor.commit",
            Pass::PairForces => "contact.pair_forces",
            Pass::BodyReduce => "rigid.body_reduce",
            Pass::SecondHalf => "integrate.second_half",
        }
    }

    /// Passes that only scenes with rigid bodies run.
    pub fn needs_bodies(self) -> bool {
        matches!(self, Pass::BodyFirstHalf | Pass::BodyReduce)
    }
}

/// Every pass of a step, in order.
pub const STEP: [Pass; 8] = [
    Pass::BodyFirstHalf,
    Pass::FirstHalf,
    Pass::GridBin,
    Pass::Build,
    Pass::Commit,
    Pass::PairForces,
    Pass::BodyReduce,
    Pass::SecondHalf,
];

/// What computes the forces of a state without advancing it (the tail of a step between the
/// drift and the second half-kick): the neighbour update and the contacts.
pub const FORCES: [Pass; 5] = [Pass::GridBin, Pass::Build, Pass::Commit, Pass::PairForces, Pass::BodyReduce];

/// The passes of a step for a scene with or without bodies.
pub fn plan(has_bodies: bool) -> Vec<Pass> {
    STEP.iter().copied().filter(|p| has_bodies || !p.needs_bodies()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_module_docs_list_the_step() {
        let doc = include_str!("step.rs");
        let listed: Vec<&str> = doc
            .lines()
            .filter_map(|l| l.strip_prefix("//!   "))
            .map(|l| l.split_whitespace().next().unwrap())
            .collect();
        let labels: Vec<&str> = STEP.iter().map(|p| p.label()).collect();
        assert_eq!(listed, labels);
        assert_eq!(plan(false).len(), 6);
        assert_eq!(plan(true).len(), 8);
    }
}
