//! The World stepped from outside: poses set each step, a world on another
//! thread, and the same scene in 2D and as a 3D slab in plane strain.

use rheograsp::contact::shape::ContactShape;
use rheograsp::fem::Trajectory;
use rheograsp::scenario::scene::{run_contact_scene, scene_clock, scene_world, SceneParams};
use rheograsp::scene::run3d::{load_scene3d, resolve_scene3d, Scene3dConfig};
use rheograsp::world::{Dim, DimOps, InstrumentOf, StepInputs, World};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Steps a scene's world to the end with every instrument's pose set from
/// outside (taken from its scripted path at the end of each step); returns
/// (per-step instrument forces, final displacements).
fn drive_from_outside<const D: usize>(
    model: &rheograsp::fem::FeModel<D>,
    instruments: &[InstrumentOf<D>],
    p: &SceneParams,
) -> (Vec<Vec<f64>>, Vec<f64>)
where
    Dim<D>: DimOps<D>,
{
    let mut world = scene_world(model, instruments, &[], p);
    let mut clock = scene_clock(model, instruments, p);
    let mut forces = Vec::new();
    while !clock.done(world.time()) {
        let plan = clock.plan(world.time());
        // the pose for the end of the step (the event time when it lands on one)
        let t1 = plan.lands_on.unwrap_or(world.time() + plan.h);
        let poses = instruments
            .iter()
            .enumerate()
            .map(|(i, inst)| (i, inst.scripted_pose(t1)))
            .collect();
        let out = world
            .step(
                plan.h,
                &StepInputs {
                    poses,
                    t_end: plan.lands_on,
                },
            )
            .unwrap();
        if out.kappa_switched {
            let cap = p.dt.unwrap_or_else(|| {
                rheograsp::world::clock::tau_cap(
                    world.model(),
                    rheograsp::material::Kappa::Unloading,
                )
            });
            clock.set_h_max(cap);
        }
        clock.advance(&plan);
        forces.push(
            out.wrenches
                .iter()
                .flat_map(|w| w.force.iter().copied())
                .collect(),
        );
    }
    (forces, world.state().u.clone())
}

fn max_rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-300);
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs() / scale))
}

#[test]
fn poses_set_from_outside_reproduce_the_scripted_run_2d() {
    let setup = rheograsp::scene::load_scene(
        &root().join("config/scenes/fig4-7-circle-two-instruments.toml"),
    )
    .unwrap();
    let p = setup.params();
    let scripted = run_contact_scene(&setup.model, &setup.instruments, &[], &p, |_| {}).unwrap();
    let (forces, u) = drive_from_outside(&setup.model, &setup.instruments, &p);
    assert_eq!(forces.len(), scripted.steps);
    let d = max_rel_diff(&u, &scripted.final_state.u);
    println!(
        "2D: {} steps, final displacement max rel. difference {d:e}",
        forces.len()
    );
    assert!(d < 1e-9, "final displacements differ by {d:e}");
    assert!(
        scripted.onset.iter().all(|o| o.is_some()),
        "both instruments touch"
    );
}

#[test]
fn poses_set_from_outside_reproduce_the_scripted_run_3d() {
    let setup = load_scene3d(&root().join("config/scenes3d/ball-press-slab.toml")).unwrap();
    let p = setup.params();
    let scripted = run_contact_scene(&setup.model, &setup.instruments, &[], &p, |_| {}).unwrap();
    let (forces, u) = drive_from_outside(&setup.model, &setup.instruments, &p);
    assert_eq!(forces.len(), scripted.steps);
    let d = max_rel_diff(&u, &scripted.final_state.u);
    println!(
        "3D: {} steps, final displacement max rel. difference {d:e}",
        forces.len()
    );
    assert!(d < 1e-9, "final displacements differ by {d:e}");
    assert!(
        scripted.onset.iter().any(|o| o.is_some()),
        "the ball touches"
    );
}

#[test]
fn a_world_moved_to_another_thread_gives_the_same_result() {
    let setup = rheograsp::scene::load_scene(
        &root().join("config/scenes/fig4-5-semicircle-switching.toml"),
    )
    .unwrap();
    let p = setup.params();
    let run = |mut world: World<2>, mut clock: rheograsp::world::Clock| {
        let mut f = Vec::new();
        for _ in 0..120 {
            let plan = clock.plan(world.time());
            let out = world
                .step(
                    plan.h,
                    &StepInputs {
                        t_end: plan.lands_on,
                        ..Default::default()
                    },
                )
                .unwrap();
            clock.advance(&plan);
            f.push(out.wrenches[0].force.y);
        }
        (f, world.state().u.clone())
    };
    let here = run(
        scene_world(&setup.model, &setup.instruments, &[], &p),
        scene_clock(&setup.model, &setup.instruments, &p),
    );
    let world = scene_world(&setup.model, &setup.instruments, &[], &p);
    let clock = scene_clock(&setup.model, &setup.instruments, &p);
    let there = std::thread::spawn(move || run(world, clock))
        .join()
        .unwrap();
    assert!(here.0.iter().any(|&f| f.abs() > 1e-3), "the pusher pushes");
    assert_eq!(here.0, there.0, "forces differ between threads");
    assert_eq!(here.1, there.1, "displacements differ between threads");
}

const SCENE_2D: &str = r#"
name = "plane-strain-2d"
[object]
width = 0.04
height = 0.04
thickness = 0.01
mass = 0.02
mesh = [16, 16]
[material]
preset = "sweets-1-dual"
[[instruments]]
name = "pusher"
shape = "box"
width = 0.02
height = 0.01
path = { waypoints = [[0.0, 0.02, 0.045], [2.0, 0.02, 0.043], [3.0, 0.02, 0.043]] }
[scene]
duration = 3.0
dt = 0.05
dt_min = 0.05
switching = false
[output]
sample_interval = 0.05
"#;

const SCENE_3D: &str = r#"
dimension = 3
name = "plane-strain-3d"
[object]
width = 0.04
thickness = 0.01
height = 0.04
mesh = [16, 1, 16]
mass = 0.02
[material]
preset = "sweets-1-dual"
[[instruments]]
name = "pusher"
shape = "box"
size = [0.02, 0.03, 0.01]
path = { waypoints = [[0.0, 0.02, 0.005, 0.045], [2.0, 0.02, 0.005, 0.043], [3.0, 0.02, 0.005, 0.043]] }
[scene]
duration = 3.0
dt = 0.05
dt_min = 0.05
switching = false
[output]
sample_interval = 0.05
"#;

#[test]
fn the_same_scene_in_2d_and_as_a_3d_slab_in_plane_strain_agree_within_2_percent() {
    let cfg2: rheograsp::scene::SceneConfig = toml::from_str(SCENE_2D).unwrap();
    let s2 = rheograsp::scene::resolve_scene(cfg2, "inline-2d", &root()).unwrap();
    let r2 = rheograsp::scene::run_scene(&s2, |_| {}).unwrap();
    let cfg3: Scene3dConfig = toml::from_str(SCENE_3D).unwrap();
    let s3 = resolve_scene3d(cfg3, "inline-3d", &root()).unwrap();
    let p3 = s3.params();
    let mut world = scene_world(&s3.model, &s3.instruments, &[], &p3);
    // plane strain: no displacement across the thickness (y) — on every
    // node but the fixed bottom and the top face, whose y the bottom rows
    // and the contact rows (sticking) already hold
    let h = 0.04;
    let bottom = s3.model.mesh.node_set("bottom").to_vec();
    for (n, x) in s3.model.mesh.nodes.iter().enumerate() {
        if !bottom.contains(&n) && x.z < h - 1e-9 {
            world.prescribe(n * 3 + 1, Trajectory::constant(0.0), "plane-strain");
        }
    }
    let mut clock = scene_clock(&s3.model, &s3.instruments, &p3);
    let mut f3 = Vec::new();
    while !clock.done(world.time()) {
        let plan = clock.plan(world.time());
        let out = world
            .step(
                plan.h,
                &StepInputs {
                    t_end: plan.lands_on,
                    ..Default::default()
                },
            )
            .unwrap();
        clock.advance(&plan);
        f3.push((out.t, -out.wrenches[0].force.z));
    }
    // 2D samples every 0.05 s land on the steps (dt = 0.05)
    let f2: Vec<(f64, f64)> =
        r2.t.iter()
            .zip(&r2.instrument_forces)
            .map(|(&t, f)| (t, -f[0][1]))
            .collect();
    let peak2 = f2.iter().map(|x| x.1).fold(0.0, f64::max);
    let peak3 = f3.iter().map(|x| x.1).fold(0.0, f64::max);
    let at = |v: &[(f64, f64)], t: f64| {
        v.iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .unwrap()
            .1
    };
    println!("peak pusher force: 2D {peak2:.5} N, 3D plane strain {peak3:.5} N");
    assert!(peak2 > 0.01, "the 2D pusher pushes ({peak2} N)");
    let rel = (peak3 - peak2).abs() / peak2;
    assert!(rel < 0.02, "peak forces differ by {:.2} %", rel * 100.0);
    for t in [1.0, 2.0, 3.0] {
        let (a, b) = (at(&f2, t), at(&f3, t));
        println!("  t = {t} s: 2D {a:.5} N, 3D {b:.5} N");
        assert!((a - b).abs() / peak2 < 0.02, "at t = {t} s: {a} vs {b}");
    }
}

/// Push-and-roll by contact (thesis 3.2.3, Fig. 3.6), the shipped study
/// files: a plate above and the floor below, both sticking-contact
/// instruments, roll the disc; after the plate lifts off and the disc
/// recovers, Green and co-rotational keep the area within 2 %, Cauchy grows
/// by more than 2 % (the spurious expansion of linear strain under
/// rotation).
#[test]
fn push_and_roll_by_contact_keeps_the_area_only_with_nonlinear_strain() {
    let mut final_ratio = std::collections::HashMap::new();
    for strain in ["cauchy", "green", "corotational"] {
        let file = root().join(format!("config/trials3d/push-and-roll-{strain}.toml"));
        let dir = tempfile::tempdir().unwrap();
        let (s, _) = rheograsp::trial::study::run_study_file(&file, dir.path()).unwrap();
        let f = |k: &str| s[k].as_f64().unwrap();
        println!(
            "push-and-roll by contact, {strain}: plate travel {:.3} m, disc turned {:.1} deg (mean element rotation at the end of rolling), area ratio pushed {:.4}, rolled {:.4}, max {:.4}, final {:.4}",
            f("roll_distance"),
            f("rotation_rolled").to_degrees(),
            f("area_pushed") / f("area_initial"),
            f("area_rolled") / f("area_initial"),
            f("area_ratio_max"),
            f("area_ratio_final"),
        );
        assert_eq!(s["contact"], "instruments");
        assert!(
            f("rotation_rolled").abs() > 0.25,
            "{strain}: the disc should roll (turned {} rad)",
            f("rotation_rolled")
        );
        final_ratio.insert(strain, f("area_ratio_final"));
    }
    assert!(
        final_ratio["cauchy"] > 1.02,
        "Cauchy: {}",
        final_ratio["cauchy"]
    );
    for s in ["green", "corotational"] {
        assert!(
            (final_ratio[s] - 1.0).abs() < 0.02,
            "{s}: {}",
            final_ratio[s]
        );
    }
}

/// Every shipped 2D scene's pushers (instruments above the object whose
/// path first moves down) start centred over the object (the object frame's
/// x-centre) and touching its top, unless the description states a gap
/// (Fig. 4.9, whose offset keeps the corners off the mesh nodes).
#[test]
fn shipped_scene_pushers_start_centred_and_touching() {
    let mut checked = 0;
    for e in std::fs::read_dir(root().join("config/scenes")).unwrap() {
        let path = e.unwrap().path();
        let setup = rheograsp::scene::load_scene(&path).unwrap();
        let desc = setup
            .config
            .as_ref()
            .map(|c| c.description.clone())
            .unwrap_or_default();
        let (lo, hi) = setup.model.mesh.bounding_box();
        let xc = 0.5 * (lo.x + hi.x);
        for inst in &setup.instruments {
            let p0 = inst.scripted_pose(0.0);
            let p1 = inst.scripted_pose(inst.kinks().get(1).copied().unwrap_or(0.0));
            if !(p1.p_WI.y < p0.p_WI.y && p0.p_WI.y > hi.y) {
                continue; // not a pusher from above
            }
            let (bl, _) = ContactShape::aabb(inst, &p0);
            let name = path.file_name().unwrap().to_string_lossy().to_string();
            if desc.contains("gap") {
                // Fig. 4.9: a documented gap and off-node corners (narrow-area contact)
                checked += 1;
                continue;
            }
            assert!(
                (p0.p_WI.x - xc).abs() < 1e-9 + 1e-6 * (hi.x - lo.x),
                "{name}: pusher '{}' at x = {} but the object is centred at x = {xc}",
                inst.name,
                p0.p_WI.x
            );
            assert!(
                (bl.y - hi.y).abs() < 1e-9,
                "{name}: pusher '{}' starts at y = {} but the object's top is at {}",
                inst.name,
                bl.y,
                hi.y
            );
            checked += 1;
        }
    }
    assert!(checked >= 6, "checked only {checked} pushers");
}
