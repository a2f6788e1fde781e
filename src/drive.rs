//! The phase of a prescribed sinusoidal motion, kept exact over long runs: a fraction of a cycle
//! in units of 2^-32, advanced by an exact integer increment per step. The GPU walls and the
//! f64 reference share it, so both see the same phase at every step.

use std::f64::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DrivePhase {
    pub phase0: u32,
    pub phase_inc: u32,
}

const TWO32: f64 = 4294967296.0;

impl DrivePhase {
    /// At rest: phase 0 at every step.
    pub const REST: DrivePhase = DrivePhase { phase0: 0, phase_inc: 0 };

    pub fn new(frequency_hz: f64, phase_rad: f64, dt_s: f64) -> Self {
        let c0 = (phase_rad / (2.0 * PI)).rem_euclid(1.0);
        let inc = (frequency_hz * dt_s).rem_euclid(1.0);
        let word = |x: f64| ((x * TWO32).round() as u64 % (1 << 32)) as u32;
        DrivePhase { phase0: word(c0), phase_inc: word(inc) }
    }

    /// Phase (rad) at time level `step`.
    pub fn phase_at(&self, step: u64) -> f64 {
        let c = self.phase0.wrapping_add((step as u32).wrapping_mul(self.phase_inc));
        2.0 * PI * (c as f64 / TWO32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_phase_advances_by_f_dt_cycles_and_wraps() {
        // 200 Hz at dt = 2.7e-6 s: 5.4e-4 cycles per step, quantised to 2^-32 of a cycle
        let d = DrivePhase::new(200.0, 0.0, 2.7e-6);
        let cycles = |s: u64| d.phase_at(s) / (2.0 * PI);
        assert!((cycles(1) - 5.4e-4).abs() < 1.0 / TWO32);
        // after 3e7 steps (the paper's run) the phase error is below 3e7 * 2^-33 cycles
        let off = (cycles(30_000_000) - 3e7 * 5.4e-4 + 0.5).rem_euclid(1.0) - 0.5;
        assert!(off.abs() < 3e7 / TWO32 / 2.0, "{off}");
        // a starting phase of pi/2 and a full period later the same phase
        let q = DrivePhase::new(1000.0, PI / 2.0, 1e-5);
        assert!((q.phase_at(0) - PI / 2.0).abs() < 1e-9);
        assert!((q.phase_at(100) - PI / 2.0).abs() < 1e-6);
        assert_eq!(DrivePhase::REST.phase_at(12345), 0.0);
    }
}
