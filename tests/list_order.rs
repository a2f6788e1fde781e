//! The list order (abi SLOT_MAJOR, src/sim/neighbor.rs slot_major_for) moves the list slots,
//! never what they hold or the order of a sum: slot-major and sphere-major give the same bits,
//! and a state written in one order continues in the other as it would in its own. The one
//! test of this binary sets VIBRODEM_LIST_ORDER, which is process-wide (hence a binary of its
//! own).

mod common;
use common::*;

use vibrodem::sim::neighbor::LIST_ORDER_VAR;
use vibrodem::sim::Simulation;
use vibrodem::state::State;

/// The small apparatus (120 grains, lid, floor and cone shaken at 0.04 mm, 300 Hz; friction on):
/// its grains touch each other, the walls and the lid, and rebuild their lists as they move.
fn shaken() -> vibrodem::scenario::Scene {
    let text = include_str!("../scenarios/selftest/small_apparatus.toml");
    let mut set = vec!["particles.random.count=120".to_string()];
    for w in 0..2 {
        set.push(format!("walls.{w}.motion.amplitude_m=4e-5"));
        set.push(format!("walls.{w}.motion.frequency_hz=300"));
    }
    let set: Vec<&str> = set.iter().map(String::as_str).collect();
    scene_with(text, &set)
}

/// The shaken scene's grains poured and settled loosely (prepare, to 1e-5 J).
fn settled() -> State {
    let s = scene_with(
        include_str!("../scenarios/selftest/small_apparatus.toml"),
        &["particles.random.count=120", "prepare.settled_ke_j=1e-5"],
    );
    let path = std::env::temp_dir().join(format!("vibrodem-list-order-{}.state", std::process::id()));
    vibrodem::prepare::prepare(gpu(), &s, &path, false).unwrap_or_else(|e| panic!("{e:#}"));
    let st = State::load(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    st
}

/// Runs `steps` from `from` in `order`; returns the sampled K, K_rot and contacts, and the state
/// at the end.
fn run(order: &str, from: &State, steps: u64) -> (Vec<[u64; 3]>, State) {
    std::env::set_var(LIST_ORDER_VAR, order);
    let mut s = shaken();
    from.apply(&mut s, "<list order>").unwrap();
    let mut sim = Simulation::with_states(gpu(), std::slice::from_ref(&s), &[from]).unwrap();
    assert_eq!(sim.spec.slot_major, order == "slot");
    let series = sim.advance(steps, 250).unwrap().remove(0);
    let rows = series
        .iter()
        .map(|smp| {
            use vibrodem::observe::field;
            [smp.get(field::K).to_bits(), smp.get(field::K_ROT).to_bits(), smp.get(field::CONTACTS).to_bits()]
        })
        .collect();
    let st = sim.snapshot(&s, 0, "list order").unwrap();
    (rows, st)
}

#[test]
fn slot_major_and_sphere_major_lists_give_the_same_bits_and_swap_mid_run() {
    std::env::set_var(LIST_ORDER_VAR, "sphere");
    let start = settled();
    let (a_rows, a_st) = run("slot", &start, 6000);
    let (b_rows, b_st) = run("sphere", &start, 6000);
    assert!(a_st.pairs.len() > 50, "the scene has few contacts with a history: {}", a_st.pairs.len());
    assert_eq!(a_rows, b_rows, "the samples differ between the list orders");
    assert_eq!(a_st.pairs, b_st.pairs, "the pair histories differ between the list orders");
    assert_eq!(a_st.grains, b_st.grains);
    // a state written slot-major, continued sphere-major and slot-major: the histories go back
    // into the slots where each order keeps them
    let (c_rows, c_st) = run("sphere", &a_st, 3000);
    let (d_rows, d_st) = run("slot", &a_st, 3000);
    assert_eq!(c_rows, d_rows);
    assert_eq!(c_st.pairs, d_st.pairs);
    assert_eq!(c_st.grains, d_st.grains);
    eprintln!(
        "{} samples, {} pair histories at the swap, {} after; the same bits in both orders",
        a_rows.len() + c_rows.len(),
        a_st.pairs.len(),
        c_st.pairs.len()
    );
    std::env::remove_var(LIST_ORDER_VAR);
}
