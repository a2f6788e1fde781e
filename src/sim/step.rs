//! The step as one list of passes: the encoder records it, `Simulation::step_plan` reports it,
//! and the docs are written from it.
//!
//! In steady state a step is six dispatches (fewer without walls or rigid bodies; the first only
//! at every BUILD_PERIOD-th level), in this order:
//!   neighbor.build_lists       the neighbour lists, when the last contact pass binned the
//!                              spheres for a rebuild; otherwise an indirect dispatch of nothing
//!   contact.pair_forces        grain-grain contacts, per sphere; the spheres bin themselves
//!                              here when a rebuild is due
//!   contact.wall_forces        the walls' forces on the grains near one (an indirect dispatch
//!                              over the list the last rebuild made)
//!   rigid.body_step            members' forces reduced per body; its second half-kick, then the
//!                              next first half-kick and the move (with bodies)
//!   rigid.place_members        each member placed from its body, with its velocity (with bodies)
//!   integrate.step             each free grain's second half-kick, then the next first half-kick
//!                              and drift; the walls' motion of the next level; the rebuild trigger
//! The two kicks are split (IMM_SECOND, then IMM_FIRST) around observe.reduce on sample steps
//! and at the ends of `advance`, where the velocities must be those of a full step. The host
//! never reads the state inside this loop.

/// One labelled pass of the step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    BuildLists,
    PairForces,
    WallForces,
    BodyStep,
    PlaceMembers,
    Integrate,
    /// not part of the step: a sample record (sample steps only)
    Observe,
}

impl Pass {
    pub fn label(self) -> &'static str {
        match self {
            Pass::BuildLists => "neighbor.build_lists",
            Pass::PairForces => "contact.pair_forces",
            Pass::WallForces => "contact.wall_forces",
            Pass::BodyStep => "rigid.body_step",
            Pass::PlaceMembers => "rigid.place_members",
            Pass::Integrate => "integrate.step",
            Pass::Observe => "observe.reduce",
        }
    }

    /// Passes that only scenes with rigid bodies run.
    pub fn needs_bodies(self) -> bool {
        matches!(self, Pass::BodyStep | Pass::PlaceMembers)
    }

    /// Passes that only scenes with walls run.
    pub fn needs_walls(self) -> bool {
        matches!(self, Pass::WallForces)
    }
}

/// Every pass of a step, in order.
pub const STEP: [Pass; 6] =
    [Pass::BuildLists, Pass::PairForces, Pass::WallForces, Pass::BodyStep, Pass::PlaceMembers, Pass::Integrate];

/// The passes of a step for a scene with or without bodies and walls.
pub fn plan(has_bodies: bool, has_walls: bool) -> Vec<Pass> {
    STEP.iter().copied().filter(|p| (has_bodies || !p.needs_bodies()) && (has_walls || !p.needs_walls())).collect()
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
            .filter_map(|l| l.split_whitespace().next())
            .filter(|w| w.contains('.'))
            .collect();
        let labels: Vec<&str> = STEP.iter().map(|p| p.label()).collect();
        assert_eq!(listed, labels);
        assert_eq!(plan(false, false).len(), 3);
        assert_eq!(plan(true, true).len(), 6);
    }
}
