//! Offscreen rendering (src/render): known scenes checked pixel by pixel (each sphere's
//! projected centre has its colour, background elsewhere, near spheres hide far ones, the
//! legend's colours follow its scale, the cutaway and the container), bodies placed as the
//! simulation places them, and the command line's frames and errors.

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use vibrodem::render::{self, legend, Ball, ColorBy, Frame, Image, Options, Owner, Renderer, Size, View};
use vibrodem::scenario::{Wall, WallKind};
use vibrodem::sim::Simulation;

fn renderer() -> &'static Renderer {
    static R: OnceLock<Renderer> = OnceLock::new();
    R.get_or_init(|| Renderer::new(gpu()).unwrap())
}

fn ball(x: [f64; 3], r: f64, owner: Owner) -> Ball {
    Ball { x_m: x, radius_m: r, v_m_s: [0.0; 3], w_rad_s: [0.0; 3], owner }
}

fn frame(balls: Vec<Ball>) -> Frame {
    Frame { balls, materials: vec!["a".into(), "b".into(), "c".into()], bodies: vec!["lid".into()], ..Frame::default() }
}

fn draw(f: &Frame, view: View, color: ColorBy) -> Image {
    let opt = Options { view, color, size: Size { width: 400, height: 300 }, range: None };
    render::render(gpu(), renderer(), f, &opt).unwrap()
}

fn close(a: [u8; 3], b: [u8; 3], tol: i32) -> bool {
    (0..3).all(|k| (a[k] as i32 - b[k] as i32).abs() <= tol)
}

/// The shaded colour the renderer gives `c` at pixel (x, y) of a sphere (Lambert, light at the
/// camera): c (ambient + (1 - ambient) n_z) with n_z from the pixel centre's distance.
fn shaded(img: &Image, b: &Ball, x: u32, y: u32, c: [u8; 3]) -> [u8; 3] {
    let q = img.camera.project(b.x_m);
    let (dx, dy) = (x as f64 + 0.5 - q[0], y as f64 + 0.5 - q[1]);
    let u2 = (dx * dx + dy * dy) / (b.radius_m * img.camera.px_per_m).powi(2);
    let a = render::AMBIENT as f64;
    let s = a + (1.0 - a) * (1.0 - u2).max(0.0).sqrt();
    c.map(|v| (v as f64 * s).round() as u8)
}

fn px(img: &Image, p: [f64; 3]) -> (u32, u32) {
    let q = img.camera.project(p);
    (q[0].floor() as u32, q[1].floor() as u32)
}

#[test]
fn each_sphere_shows_its_colour_at_its_projected_centre_in_top_and_side_views() {
    let balls = vec![
        ball([0.0, 0.0, 0.0], 2e-3, Owner::Grain(0)),
        ball([0.01, 0.005, 0.002], 1.5e-3, Owner::Grain(1)),
        ball([-0.008, -0.006, -0.003], 2.5e-3, Owner::Grain(2)),
    ];
    let f = frame(balls.clone());
    for view in [View::Top, View::Side] {
        let img = draw(&f, view, ColorBy::Type);
        for (k, b) in balls.iter().enumerate() {
            let got = img.pixel_at(b.x_m);
            assert!(close(got, legend::grain_color(k), 1), "{view:?}: sphere {k} centre {got:?}");
            // 0.8 r to the right: the shading of a sphere lit from the camera
            let (x, y) = px(&img, [b.x_m[0] + 0.8 * b.radius_m, b.x_m[1], b.x_m[2]]);
            let want = shaded(&img, b, x, y, legend::grain_color(k));
            assert!(close(img.pixel(x, y), want, 2), "{view:?}: sphere {k} rim {:?}, want {want:?}", img.pixel(x, y));
            // just outside: background
            let (x, y) = px(&img, [b.x_m[0] + 1.15 * b.radius_m, b.x_m[1], b.x_m[2]]);
            assert_eq!(img.pixel(x, y), legend::BACKGROUND, "{view:?}: outside sphere {k}");
        }
        // between the spheres, and in the corners of the drawing area: background
        let empty = if view == View::Top { [0.005, -0.006, 0.0] } else { [0.005, 0.0, -0.004] };
        assert_eq!(img.pixel_at(empty), legend::BACKGROUND, "{view:?}: empty space");
        for (x, y) in [(1, 1), (1, 298), (img.camera.area_width - 2, 298)] {
            assert_eq!(img.pixel(x, y), legend::BACKGROUND, "{view:?}: corner ({x}, {y})");
        }
    }
}

#[test]
fn a_near_sphere_hides_a_far_one_whatever_the_drawing_order() {
    // Side view looks along +y (smaller y is nearer); the top view looks down (higher z nearer).
    for (view, near, far) in
        [(View::Side, [0.0, -0.01, 0.0], [0.0015, 0.01, 0.0]), (View::Top, [0.0, 0.0, 0.01], [0.0015, 0.0, -0.01])]
    {
        let (n, fa) = (ball(near, 2e-3, Owner::Grain(0)), ball(far, 2e-3, Owner::Grain(1)));
        for balls in [vec![n.clone(), fa.clone()], vec![fa.clone(), n.clone()]] {
            let img = draw(&frame(balls), view, ColorBy::Type);
            // the far sphere's centre lies under the near one's disc
            let (x, y) = px(&img, far);
            let want = shaded(&img, &n, x, y, legend::grain_color(0));
            let got = img.pixel(x, y);
            assert!(close(got, want, 2), "{view:?}: the far sphere shows through: {got:?}, want {want:?}");
        }
    }
}

#[test]
fn intersecting_spheres_meet_along_their_surfaces() {
    // A at the origin, B one radius to the right and 0.3 r nearer, overlapping A. At x = 0.2 r
    // A's surface is nearer (y = -0.98 r against -0.9 r), at x = 0.8 r B's (-1.28 r against
    // -0.6 r). A flat quad at each centre's depth would show B at both.
    let r = 2e-3;
    let a = ball([0.0, 0.0, 0.0], r, Owner::Grain(0));
    let b = ball([r, -0.3 * r, 0.0], r, Owner::Grain(1));
    for balls in [vec![a.clone(), b.clone()], vec![b.clone(), a.clone()]] {
        let img = draw(&frame(balls), View::Side, ColorBy::Type);
        let (x, y) = px(&img, [0.2 * r, 0.0, 0.0]);
        let want = shaded(&img, &a, x, y, legend::grain_color(0));
        assert!(close(img.pixel(x, y), want, 2), "at 0.2 r: {:?}, want A {want:?}", img.pixel(x, y));
        let (x, y) = px(&img, [0.8 * r, 0.0, 0.0]);
        let want = shaded(&img, &b, x, y, legend::grain_color(1));
        assert!(close(img.pixel(x, y), want, 2), "at 0.8 r: {:?}, want B {want:?}", img.pixel(x, y));
    }
}

#[test]
fn the_legend_bar_follows_its_scale_and_spheres_take_its_colours() {
    let mut balls: Vec<Ball> = (0..3)
        .map(|k| {
            let mut b = ball([0.008 * (k as f64 - 1.0), 0.0, 0.004 * k as f64], 2e-3, Owner::Grain(0));
            b.v_m_s = [k as f64, 0.0, 0.0];
            b.w_rad_s = [0.0, 0.0, 10.0 * k as f64];
            b
        })
        .collect();
    balls.push(ball([0.0, 0.0, 0.012], 1e-3, Owner::Body(0)));
    let f = frame(balls.clone());
    for (color, values, unit) in [
        (ColorBy::Speed, [0.0, 1.0, 2.0], "m/s"),
        (ColorBy::Height, [0.0, 0.004, 0.008], "m"),
        (ColorBy::Spin, [0.0, 10.0, 20.0], "rad/s"),
    ] {
        let img = draw(&f, View::Side, color);
        let bar = img.legend.bar.clone().expect("a colour key has a bar");
        assert_eq!((bar.lo, bar.hi), (values[0], values[2]), "{color:?}: the scale spans the grains");
        assert!(bar.labels[0].ends_with(unit) && bar.labels[2].ends_with(unit), "{:?}", bar.labels);
        assert!(bar.y_bottom - bar.y_top > 100, "the bar is tall enough to read");
        let xm = (bar.x0 + bar.x1) / 2;
        for y in bar.y_top..=bar.y_bottom {
            assert_eq!(img.pixel(xm, y), legend::colormap(bar.t_of_row(y)), "{color:?}: bar row {y}");
        }
        assert_eq!(img.pixel(xm, bar.y_top), legend::colormap(1.0));
        assert_eq!(img.pixel(xm, bar.y_bottom), legend::colormap(0.0));
        for (k, v) in values.iter().enumerate() {
            let got = img.pixel_at(balls[k].x_m);
            let on_bar = img.pixel(xm, bar.row_of(*v));
            assert!(close(got, on_bar, 3), "{color:?}: sphere {k} ({v}) is {got:?}, the bar there {on_bar:?}");
        }
        // the body keeps its own colour, listed under the bar
        assert!(close(img.pixel_at(balls[3].x_m), legend::body_color(0), 1));
        assert_eq!(img.legend.swatches.len(), 1);
        let s = &img.legend.swatches[0];
        assert_eq!((s.color, s.label.as_str()), (legend::body_color(0), "lid (body)"));
        // the labels are drawn: dark text right of the bar at the top and bottom rows
        let fs = legend::font_px(300);
        for yl in [bar.y_top, bar.y_bottom] {
            let dark = (bar.x1..img.width)
                .flat_map(|x| (yl.saturating_sub(fs / 2)..(yl + fs / 2).min(img.height)).map(move |y| (x, y)))
                .filter(|&(x, y)| img.pixel(x, y).iter().map(|&c| c as u32).sum::<u32>() < 384)
                .count();
            assert!(dark > 10, "{color:?}: no label text at row {yl}");
        }
    }
    // a fixed range: 1 m/s is the middle of 0..2 whatever the grains span
    let opt = Options {
        color: ColorBy::Speed,
        size: Size { width: 400, height: 300 },
        range: Some((0.0, 2.0)),
        ..Default::default()
    };
    let img = render::render(gpu(), renderer(), &frame(vec![balls[1].clone()]), &opt).unwrap();
    assert!(close(img.pixel_at(balls[1].x_m), legend::colormap(0.5), 1));
    // colour by type: one swatch per material present, in the sphere's colour
    let img =
        draw(&frame(vec![balls[0].clone(), ball([0.01, 0.0, 0.0], 2e-3, Owner::Grain(2))]), View::Side, ColorBy::Type);
    let labels: Vec<&str> = img.legend.swatches.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(labels, vec!["a", "c"]);
    for s in &img.legend.swatches {
        assert_eq!(img.pixel((s.rect[0] + s.rect[2]) / 2, (s.rect[1] + s.rect[3]) / 2), s.color);
    }
    assert_eq!(img.pixel_at([0.01, 0.0, 0.0]), img.legend.swatches[1].color);
}

#[test]
fn the_cutaway_keeps_the_grains_behind_the_axis_plane_and_whole_bodies() {
    let front = ball([-0.006, -0.004, 0.0], 2e-3, Owner::Grain(0));
    let back = ball([0.006, 0.004, 0.0], 2e-3, Owner::Grain(1));
    let body = ball([0.0, -0.004, 0.0], 2e-3, Owner::Body(0));
    let f = frame(vec![front.clone(), back.clone(), body.clone()]);
    let side = draw(&f, View::Side, ColorBy::Type);
    let cut = draw(&f, View::Cutaway, ColorBy::Type);
    assert_eq!(side.camera, cut.camera, "the cutaway is framed as the side view");
    assert!(close(side.pixel_at(front.x_m), legend::grain_color(0), 1));
    assert_eq!(cut.pixel_at(front.x_m), legend::BACKGROUND, "the front half is cut away");
    assert!(close(cut.pixel_at(back.x_m), legend::grain_color(0), 1), "the back half stays (the first material drawn)");
    assert!(close(cut.pixel_at(body.x_m), legend::body_color(0), 1), "bodies are drawn whole");
}

fn wall(kind: WallKind, normal: [f64; 3]) -> Wall {
    Wall { kind, point_m: [0.0; 3], normal, material: 0, motion: None }
}

#[test]
fn the_container_outline_follows_cylinder_and_cone() {
    // the paper's container: R = 45 mm, the cone 19 mm higher at the axis
    let (rad, rise): (f64, f64) = (0.045, 0.019);
    let mut f = frame(vec![ball([0.0, 0.0, 0.01], 2e-3, Owner::Grain(0))]);
    f.walls = vec![
        wall(WallKind::Cone { slope_rad: (rise / rad).atan(), apex_up: true }, [0.0, 0.0, 1.0]),
        wall(WallKind::Cylinder { radius_m: rad }, [0.0, 0.0, 1.0]),
    ];
    let dark = |img: &Image, p: [f64; 3]| {
        let (x, y) = px(img, p);
        (x.saturating_sub(1)..=x + 1)
            .flat_map(|x| (y.saturating_sub(1)..=y + 1).map(move |y| (x, y)))
            .any(|(x, y)| x < img.width && y < img.height && close(img.pixel(x, y), legend::LINE, 2))
    };
    for view in [View::Side, View::Cutaway] {
        let img = draw(&f, view, ColorBy::Type);
        for s in [-1.0, 1.0] {
            assert!(dark(&img, [s * rad, 0.0, -0.5 * rise]), "{view:?}: the cylinder's side at x = {}", s * rad);
            assert!(dark(&img, [s * 0.5 * rad, 0.0, -0.5 * rise]), "{view:?}: the cone's profile");
        }
        assert!(!dark(&img, [0.02, 0.0, 0.005]), "{view:?}: no line inside the container");
        assert!(img.camera.project([rad, 0.0, 0.0])[0] < img.camera.area_width as f64, "the container is framed");
    }
    let top = draw(&f, View::Top, ColorBy::Type);
    for phi in [0.3f64, 2.0, 4.0] {
        assert!(dark(&top, [rad * phi.cos(), rad * phi.sin(), 0.0]), "top: the rim at {phi} rad");
    }
}

#[test]
fn a_states_body_spheres_are_where_the_simulation_puts_them() {
    // A vane spun up for 5000 steps (turned by ~9 deg): the members the renderer places from the
    // state's centre and angle match the simulation's, and so do their velocities and spins.
    let mut t = run_header(2.7e-6, 1, [0.0, 0.0, -9.81], [-0.03, -0.03, -0.03], [0.03, 0.03, 0.03]);
    t += &material("vane", K_N, 1.3e8, 2.9e7, 2.3e5, 0.5);
    t += "[[bodies]]\nname = \"vane\"\nkind = \"vane\"\ncenter_m = [0.0, 0.0, 0.0]\nsphere_radius_m = 0.00225\nmass_kg = 0.01\ndof = \"rot_z\"\ninertia_kg_m2 = 3.53e-7\ntorque_n_m = 6e-4\nmaterial = \"vane\"\n";
    t += "[particles]\nlist = []\n";
    let s = scene(&t);
    let mut sim = Simulation::new(gpu(), std::slice::from_ref(&s)).unwrap();
    sim.advance(5000, 5000).unwrap();
    let st = sim.snapshot(&s, 0, "test").unwrap();
    let live = sim.read_state().unwrap().remove(0);
    let f = Frame::from_state(&s, &st, "test").unwrap();
    assert_eq!(f.balls.len(), live.len());
    let turn = live.iter().map(|g| g.x_m[1].abs()).fold(0.0, f64::max);
    assert!(turn > 2e-3, "the vane has turned (largest |y| {turn:.2e} m)");
    let mut worst = [0.0f64; 3];
    for (b, g) in f.balls.iter().zip(&live) {
        assert_eq!(b.owner, Owner::Body(0));
        for k in 0..3 {
            worst[0] = worst[0].max((b.x_m[k] - g.x_m[k]).abs());
            worst[1] = worst[1].max((b.v_m_s[k] - g.v_m_s[k]).abs());
            worst[2] = worst[2].max((b.w_rad_s[k] - g.w_rad_s[k]).abs());
        }
    }
    eprintln!("state vs simulation: |dx| {:.1e} m, |dv| {:.1e} m/s, |dw| {:.1e} rad/s", worst[0], worst[1], worst[2]);
    assert!(worst[0] < 1e-7 && worst[1] < 1e-4 && worst[2] < 1e-3, "{worst:?}");
}

// ---- the command line ----

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vibrodem"))
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vibrodem-render-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn files_in(d: &Path) -> Vec<String> {
    match std::fs::read_dir(d) {
        Ok(rd) => {
            let mut v: Vec<String> = rd.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
            v.sort();
            v
        }
        Err(_) => Vec::new(),
    }
}

fn small_bed() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/small_bed.toml")
}

#[test]
fn run_writes_frames_and_snapshot_draws_a_run_folder() {
    let d = tmpdir("frames");
    let out = d.join("run");
    let o = bin()
        .arg("run")
        .arg(small_bed())
        .args(["--steps", "400", "--dump-every", "200", "--snapshot-every", "200", "--snapshot-size", "160x120"])
        .args(["--snapshot-color", "speed", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        files_in(&out.join("frames")),
        vec!["00001.png", "00002.png", "00003.png"],
        "frames at steps 0, 200, 400"
    );
    let img = image::open(out.join("frames/00003.png")).unwrap();
    assert_eq!((img.width(), img.height()), (160, 120));
    // the frames do not change the run's results
    let plain = d.join("plain");
    let o = bin()
        .arg("run")
        .arg(small_bed())
        .args(["--steps", "400", "--dump-every", "200", "--out"])
        .arg(&plain)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["series.csv", "dump.lammpstrj"] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(plain.join(f)).unwrap(),
            "{f} differs with frames"
        );
    }
    // the run folder: its dump's last frame, the scenario named by summary.json
    let png = d.join("snap/last.png");
    let o = bin()
        .arg("snapshot")
        .arg(&out)
        .args(["--view", "top", "--size", "320x240", "--out"])
        .arg(&png)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (320, 240));
    let grains = img.pixels().filter(|p| p.0 == legend::grain_color(0)).count();
    assert!(grains >= 30, "the grains' centres show their colour ({grains} px)");
    // a run folder with a lid: its spheres in the body's colour; a scenario it does not fit is refused
    let app = d.join("apparatus");
    let scen = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/selftest/small_apparatus.toml");
    let o =
        bin().arg("run").arg(&scen).args(["--steps", "1", "--dump-every", "1", "--out"]).arg(&app).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = bin().arg("snapshot").arg(&app).args(["--size", "320x240", "--out"]).arg(&png).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&png).unwrap().to_rgb8();
    assert!(img.pixels().filter(|p| p.0 == legend::body_color(0)).count() >= 10, "the lid is drawn");
    let o = bin()
        .arg("snapshot")
        .arg(&app)
        .arg("--scenario")
        .arg(small_bed())
        .arg("--out")
        .arg(d.join("no.png"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code() == Some(2) && err.contains("dump.lammpstrj"), "{err}");
    assert!(!d.join("no.png").exists());
    // a second, shorter run in the same folder leaves no stale frames of the first
    let o = bin()
        .arg("run")
        .arg(small_bed())
        .args(["--steps", "200", "--snapshot-every", "200", "--snapshot-size", "160x120", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(files_in(&out.join("frames")), vec!["00001.png", "00002.png"]);
}

#[test]
fn bad_snapshot_input_is_a_clear_error_and_writes_nothing() {
    let d = tmpdir("bad");
    let dump = d.join("bed.lammpstrj");
    std::fs::write(
        &dump,
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\nITEM: ATOMS id type x y z radius\n1 1 0 0 0 0.002\n",
    )
    .unwrap();
    let state = d.join("bed.state");
    std::fs::write(&state, b"VIBRODEM-STATE 1\n{}\n").unwrap();
    let text = d.join("notes.txt");
    std::fs::write(&text, "hello").unwrap();
    let out = d.join("out/frame.png");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let cases: Vec<(&str, Vec<String>, &str)> = vec![
        ("view", vec![s(&dump), "--view".into(), "front".into()], "front"),
        ("colour", vec![s(&dump), "--color".into(), "temperature".into()], "temperature"),
        ("zero size", vec![s(&dump), "--size".into(), "0x100".into()], "at least 1"),
        ("bad size", vec![s(&dump), "--size".into(), "big".into()], "WxH"),
        ("size above the limit", vec![s(&dump), "--size".into(), "1000000x10".into()], "max_texture_dimension_2d"),
        ("range", vec![s(&dump), "--range".into(), "2..1".into()], "LO..HI"),
        ("missing input", vec![s(&d.join("nothing.state"))], "cannot read"),
        ("state without scenario", vec![s(&state)], "--scenario"),
        ("not an input", vec![s(&text)], "neither"),
        ("folder", vec![s(&d)], "not a run folder"),
    ];
    for (name, args, says) in cases {
        let o = bin().arg("snapshot").args(&args).arg("--out").arg(&out).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        eprintln!("{name}: exit {:?}: {}", o.status.code(), err.trim());
        assert_eq!(o.status.code(), Some(2), "{name}: bad input exits 2");
        assert!(err.contains(says), "{name}: the message should say {says:?}");
        assert!(!err.contains("panicked"), "{name}");
        assert!(files_in(&d.join("out")).is_empty(), "{name}: something was written");
    }
    // the same dump renders
    let o = bin().arg("snapshot").arg(&dump).args(["--size", "64x48", "--out"]).arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.exists());
}

#[test]
fn runs_refuse_bad_frame_options_and_a_failed_run_leaves_no_frames() {
    let d = tmpdir("run-bad");
    for (name, extra) in [
        ("every 0", vec!["--snapshot-every", "0"]),
        ("size 0", vec!["--snapshot-every", "100", "--snapshot-size", "0x5"]),
        ("size above the limit", vec!["--snapshot-every", "100", "--snapshot-size", "1000000x10"]),
        ("view", vec!["--snapshot-every", "100", "--snapshot-view", "front"]),
    ] {
        let out = d.join(name.replace(' ', "_"));
        let o = bin().arg("run").arg(small_bed()).args(&extra).arg("--out").arg(&out).output().unwrap();
        eprintln!("{name}: exit {:?}: {}", o.status.code(), String::from_utf8_lossy(&o.stderr).trim());
        assert_eq!(o.status.code(), Some(2), "{name}");
        assert!(files_in(&out).is_empty(), "{name}: {:?}", files_in(&out));
    }
    // far too soft and too fast (tests/cli.rs): the run stops unstable after a few frames
    let text = std::fs::read_to_string(small_bed())
        .unwrap()
        .replace("k_n = 6.1e7", "k_n = 1e3")
        .replace("speed_m_s = 0.1", "speed_m_s = 3.0");
    let scen = d.join("unstable.toml");
    std::fs::write(&scen, text).unwrap();
    let out = d.join("unstable");
    let o = bin()
        .arg("run")
        .arg(&scen)
        .args(["--allow-large-dt", "--snapshot-every", "50", "--snapshot-size", "64x48", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    // only the state at its last good check (tests/cli.rs), no frames
    assert!(
        files_in(&out) == vec!["last_good.state".to_string()],
        "a failed run left {:?} (frames: {:?})",
        files_in(&out),
        files_in(&out.join("frames"))
    );
}

#[test]
fn a_sweep_writes_each_points_frames_and_the_same_results() {
    let d = tmpdir("sweep");
    let scen = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/sweep_bed.toml");
    let mut csv = Vec::new();
    for (k, frames) in [(0, false), (1, true)] {
        let out = d.join(format!("out{k}"));
        let mut c = bin();
        c.arg("sweep").arg(&scen).args(["--over", "f=100,200", "--out"]).arg(&out);
        if frames {
            // 2000 + 4000 steps per point: frames at 0, 2500, 5000
            c.args(["--snapshot-every", "2500", "--snapshot-size", "96x72", "--snapshot-view", "cutaway"]);
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        csv.push(std::fs::read(out.join("points.csv")).unwrap());
        if frames {
            assert_eq!(files_in(&out.join("frames")), vec!["p0000", "p0001"]);
            for p in ["p0000", "p0001"] {
                assert_eq!(files_in(&out.join("frames").join(p)), vec!["00001.png", "00002.png", "00003.png"], "{p}");
            }
        } else {
            assert!(!out.join("frames").exists());
        }
    }
    assert_eq!(csv[0], csv[1], "frames change the sweep's results");
}
