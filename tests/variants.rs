//! Every composed kernel variant compiles, and a scene turns on only the effects it calls for.

mod common;
use common::*;

use vibrodem::gpu::pipeline::{self, Specialisation};
use vibrodem::sim::{self, Simulation};

#[test]
fn every_effect_combination_compiles() {
    let gpu = gpu();
    let mut n = 0;
    for bits in 0..128u32 {
        let spec = Specialisation {
            rotation: bits & 1 != 0,
            friction: bits & 2 != 0,
            gravity: bits & 4 != 0,
            compensated: bits & 8 != 0,
            energy: bits & 64 != 0,
            floor_count: bits & 64 == 0,
            n_per_replica: 7,
            n_replicas: 3,
            n_grains: if bits & 32 != 0 { 5 } else { 7 },
            n_types: 2,
            n_walls: if bits & 16 != 0 { 4 } else { 0 },
            n_bodies: if bits & 32 != 0 { 2 } else { 0 },
            n_tracers: if bits & 16 != 0 { 3 } else { 0 },
            max_nbr: 24,
            texel_shift: 8,
            nbr_shift: 8,
            nbr_rows: 2,
            nbr_layers: 1,
            // both list orders compile in every variant
            slot_major: bits & 1 == 0,
        };
        for def in sim::all_kernels() {
            pipeline::build(gpu, def, &spec).unwrap_or_else(|e| panic!("{e:#}"));
            n += 1;
        }
    }
    eprintln!("{n} pipelines compiled");
    assert_eq!(n, 128 * sim::all_kernels().len());
}

#[test]
fn scenes_turn_on_only_the_effects_they_use() {
    let gpu = gpu();
    // frictionless, no gravity, no walls: no tangential history, no rotation, no gravity, no walls
    let mut t = run_header(1e-6, 1, [0.0; 3], [-0.01; 3], [0.01; 3]);
    t += &material("grain", K_N, 0.0, 0.0, 0.0, 0.0);
    t += &particle([0.0; 3], [0.0; 3], [0.0; 3]);
    let s = scene(&t);
    let sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    assert!(!sim.spec.friction && !sim.spec.rotation && !sim.spec.gravity);
    assert_eq!(sim.spec.n_walls, 0, "the wall loop is compiled out (N_WALLS = 0)");
    assert_eq!(
        sim.step_plan(),
        ["neighbor.build_lists", "contact.pair_forces", "integrate.step"],
        "no wall pass without walls"
    );
    // friction turns on history and rotation; walls and gravity as given
    let mut t = run_header(1e-6, 1, [0.0, 0.0, -9.81], [-0.01; 3], [0.01; 3]);
    t += &material("grain", K_N, 1.3e8, 0.0, 0.0, 0.5);
    t += &wall([0.0, 0.0, -0.005], [0.0, 0.0, 1.0], "grain");
    t += &particle([0.0; 3], [0.0; 3], [0.0; 3]);
    let s = scene(&t);
    let sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    assert!(sim.spec.friction && sim.spec.rotation && sim.spec.gravity);
    assert_eq!(sim.spec.n_walls, 1);
    // rotation can be switched off explicitly while friction stays on
    let s = scene_with(&t, &["effects.rotation=false"]);
    let sim = Simulation::new(gpu, std::slice::from_ref(&s)).unwrap();
    assert!(sim.spec.friction && !sim.spec.rotation);
    // a step without bodies is four passes (lists, contacts, walls, integration), whatever else
    // the scene has; the list pass is an indirect dispatch of no workgroups unless a rebuild is
    // due, the wall pass one over the grains near a wall
    assert_eq!(
        sim.step_plan(),
        ["neighbor.build_lists", "contact.pair_forces", "contact.wall_forces", "integrate.step"]
    );
}

#[test]
fn lists_held_in_texture_layers_give_the_same_numbers() {
    // The neighbour lists' partners live in a 2-D array texture, in layers when one layer of the
    // adapter's largest texture is too small (130M spheres x 16 slots need two of 32768^2). A
    // device told that textures are at most 64 texels wide holds the 3 x 400 grains' 19,200
    // slots (three pours at different speeds) in 5 layers of 64 x 64: every number, and the
    // contacts read back, must be those of the lists in one layer.
    let poured = |speed_m_s: f64| {
        let speed = format!("particles.random.speed_m_s={speed_m_s}");
        scene_with(vibrodem::scenario::DEFAULT_SCENARIO, &["particles.random.box_hi_m=[0.02, 0.02, 0.032]", &speed])
    };
    let scenes = vec![poured(0.5), poured(0.4), poured(0.3)];
    let s = &scenes[2];
    let mut small = vibrodem::gpu::Gpu::new(None).unwrap();
    small.limits.max_texture_dimension_2d = 64;
    let mut one = Simulation::new(gpu(), &scenes).unwrap();
    let mut layered = Simulation::new(&small, &scenes).unwrap();
    assert_eq!((one.spec.nbr_shift, layered.spec.nbr_shift, layered.spec.nbr_rows), (8, 6, 64));
    assert!(layered.spec.n_per_replica * 3 * layered.spec.max_nbr > 4 * 64 * 64, "more than four layers");
    let a = one.advance(2000, 100).unwrap();
    let b = layered.advance(2000, 100).unwrap();
    let contacts = a[0].last().unwrap().get(vibrodem::observe::field::CONTACTS);
    assert!(contacts > 20.0, "the bed must be in contact");
    assert_eq!(a, b);
    // the last replica's contacts, in the last layers; each replica's pairs are its own
    let (sa, sb) = (one.snapshot(s, 2, "").unwrap(), layered.snapshot(s, 2, "").unwrap());
    assert!(sa.pairs.len() > 10, "touching pairs with histories: {}", sa.pairs.len());
    assert_eq!(sa.pairs, sb.pairs);
    assert_ne!(sa.pairs, one.snapshot(&scenes[0], 0, "").unwrap().pairs);
}

#[test]
fn replicas_with_fewer_grains_than_walls_all_feel_their_walls_move() {
    // integrate.step runs one invocation per free grain, and its first R * N_WALLS invocations
    // also store the walls' motion of the level: 80 replicas of one grain in the default box (5
    // walls, the floor vibrating) need 400 of them, more than the 80 grains' two workgroups.
    // Every replica is the same scene: each must give replica 0's numbers, bit for bit.
    let s = scene_with(
        vibrodem::scenario::DEFAULT_SCENARIO,
        &["particles.random.count=1", "particles.random.box_hi_m=[0.02, 0.02, 0.006]"],
    );
    assert_eq!(s.walls.len(), 5);
    let scenes = vec![s; 80];
    let mut sim = Simulation::new(gpu(), &scenes).unwrap();
    let got = sim.advance(4000, 500).unwrap();
    let floor = vibrodem::observe::field::FLOOR_COLLISIONS;
    let hits: f64 = got[0].iter().map(|x| x.get(floor)).sum();
    assert!(hits > 0.0, "the grain must reach the vibrating floor");
    for (r, g) in got.iter().enumerate() {
        assert_eq!(g, &got[0], "replica {r} differs from replica 0");
    }
}

#[test]
fn two_dimensional_dispatch_gives_the_same_numbers() {
    // The default scene's 400 grains poured from a low box (32 mm) at 0.5 m/s, x 3 replicas, in 64-wide workgroups:
    // 19 workgroups. With at most 4 per dimension the passes run as a 4 x 5 grid (the layout that
    // spheres x replicas past 4,194,240 need on a 65,535 limit); every number must be the
    // one-dimensional run's.
    let gpu = gpu();
    let s = scene_with(
        vibrodem::scenario::DEFAULT_SCENARIO,
        &["particles.random.box_hi_m=[0.02, 0.02, 0.032]", "particles.random.speed_m_s=0.5"],
    );
    let scenes = vec![s.clone(), s.clone(), s];
    let mut one = Simulation::new(gpu, &scenes).unwrap();
    let mut two = Simulation::new(gpu, &scenes).unwrap();
    two.dispatch_limit = 4;
    let a = one.advance(2000, 100).unwrap();
    let b = two.advance(2000, 100).unwrap();
    let contacts: f64 = a.iter().map(|r| r.last().unwrap().get(vibrodem::observe::field::CONTACTS)).sum();
    eprintln!("{} spheres in 3 replicas: {contacts} contacts at the end, 2-D grid equal to 1-D", one.n);
    assert!(contacts > 50.0, "the bed must be in contact");
    assert_eq!(a, b);
    assert_eq!(one.read_state().unwrap(), two.read_state().unwrap());
}

#[test]
fn an_effect_a_scene_lacks_leaves_no_work_in_its_kernels() {
    // Each kernel specialised as a scene without the effect (naga evaluates the override
    // constants): the bindings that only the effect touches are no longer touched at all.
    let base = Specialisation {
        rotation: true,
        friction: true,
        gravity: true,
        compensated: true,
        energy: true,
        floor_count: true,
        n_per_replica: 100,
        n_replicas: 1,
        n_grains: 80,
        n_types: 2,
        n_walls: 2,
        n_bodies: 1,
        n_tracers: 5,
        max_nbr: 24,
        texel_shift: 8,
        nbr_shift: 8,
        nbr_rows: 4,
        nbr_layers: 1,
        slot_major: false,
    };
    let uses = |name: &str, spec: &Specialisation| -> Vec<&'static str> {
        let def = sim::all_kernels().into_iter().find(|k| k.name == name).unwrap();
        pipeline::specialised_bindings(def, spec).unwrap()
    };
    let off: [(&str, Specialisation, &[&str], &[&str]); 7] = [
        (
            "no friction",
            Specialisation { friction: false, ..base.clone() },
            &["contact.pair_forces", "contact.wall_forces", "neighbor.build_lists"],
            // (the lists' partners, t_nbr / s_nbr, are used with or without friction)
            &["s_hist", "touch", "wall_hist"],
        ),
        // a body still takes its members' torques when grains do not spin
        (
            "no rotation",
            Specialisation { rotation: false, ..base.clone() },
            // rigid.place_members still gives members their body's spin (dumps show it)
            &["contact.pair_forces"],
            &["t_omega"],
        ),
        (
            "no rotation, no bodies",
            Specialisation { rotation: false, n_bodies: 0, ..base.clone() },
            &["contact.pair_forces", "integrate.step"],
            &["t_omega", "s_omega", "s_torque", "t_torque"],
        ),
        (
            "no walls",
            Specialisation { n_walls: 0, ..base.clone() },
            // (contact.wall_forces is not even built without walls: scenes_turn_on_only_the_effects_they_use)
            &["neighbor.build_lists", "integrate.step"],
            &["walls", "t_walls", "wall_hist", "wall_obs", "wall_mask", "wall_now"],
        ),
        (
            "no bodies",
            Specialisation { n_bodies: 0, ..base.clone() },
            // contact.pair_forces tells members by index (N_GRAINS), integrate.step runs over
            // the free grains: they read nothing of the bodies with or without them
            &["neighbor.build_lists", "observe.reduce"],
            &["body_of", "bodies", "local"],
        ),
        (
            "no energy budget",
            Specialisation { energy: false, ..base.clone() },
            &["contact.pair_forces", "contact.wall_forces", "observe.reduce"],
            &["s_work"],
        ),
        ("no tracers", Specialisation { n_tracers: 0, ..base.clone() }, &["observe.reduce"], &["tracers"]),
    ];
    for (what, spec, kernels, gone) in off {
        for k in kernels {
            let (with, without) = (uses(k, &base), uses(k, &spec));
            eprintln!("{what}: {k} touches {} bindings instead of {}", without.len(), with.len());
            for b in gone {
                assert!(!without.contains(b), "{what}: {k} still touches `{b}`");
            }
            assert!(without.len() < with.len(), "{what}: {k} lost nothing");
        }
    }
}
