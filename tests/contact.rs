//! Instruments, contact onset / constraints / loss and κ switching (thesis 4.2).
#![allow(clippy::result_large_err)]

use nalgebra::Vector2;
use rheograsp::contact::geometry::{point_in_triangle, signed_area};
use rheograsp::contact::*;
use rheograsp::scene::*;
use rheograsp::trial::protocol::{
    run_protocol, IntegratorKind, IntegratorSettings, ProtocolSpec, PushMode,
};
use std::path::Path as FsPath;

mod common;

fn scene(text: &str) -> Result<SceneSetup, SceneError> {
    let cfg: SceneConfig = toml::from_str(text).map_err(|e| SceneError::Parse {
        file: "test".into(),
        message: e.to_string(),
    })?;
    resolve_scene(cfg, "test.toml", FsPath::new("config/scenes"))
}

fn box_spec(w: f64, h: f64) -> ShapeSpec {
    ShapeSpec {
        shape: ShapeKind::Box,
        width: Some(w),
        height: Some(h),
        radius: None,
        length: None,
        points: None,
        segments: 48,
    }
}

#[test]
fn signed_area_is_eq_4_3() {
    let a = Vector2::new(0.0, 0.0);
    let b = Vector2::new(2.0, 0.0);
    let c = Vector2::new(0.0, 1.0);
    assert!((signed_area(&a, &b, &c) - 1.0).abs() < 1e-15);
    assert!((signed_area(&a, &c, &b) + 1.0).abs() < 1e-15);
    assert!(point_in_triangle(&Vector2::new(0.5, 0.25), &a, &b, &c, 0.0));
    assert!(point_in_triangle(&Vector2::new(1.0, 0.0), &a, &b, &c, 0.0)); // on an edge
    assert!(!point_in_triangle(&Vector2::new(1.5, 0.5), &a, &b, &c, 0.0));
}

#[test]
fn paths_interpolate_and_velocity_segments_agree() {
    let p = Path::new(
        "p",
        vec![
            Waypoint {
                t: 1.0,
                x: 0.0,
                y: 1.0,
                angle: 0.0,
            },
            Waypoint {
                t: 3.0,
                x: 2.0,
                y: 0.0,
                angle: 1.0,
            },
        ],
    )
    .unwrap();
    let q = p.pose(2.0);
    assert!((q.p - Vector2::new(1.0, 0.5)).norm() < 1e-15 && (q.angle - 0.5).abs() < 1e-15);
    assert!((q.v - Vector2::new(1.0, -0.5)).norm() < 1e-15 && (q.omega - 0.5).abs() < 1e-15);
    assert_eq!(p.pose(0.0).p, Vector2::new(0.0, 1.0));
    assert_eq!(p.pose(9.0).p, Vector2::new(2.0, 0.0));
    let spec = PathSpec {
        start: Some(vec![0.0, 1.0, 0.0]),
        t0: 1.0,
        velocities: Some(vec![vec![2.0, 1.0, -0.5, 0.5]]),
        ..Default::default()
    };
    let v = Path::from_spec("v", &spec).unwrap();
    for t in [0.5, 1.5, 2.2, 3.0, 4.0] {
        assert!((v.pose(t).p - p.pose(t).p).norm() < 1e-14);
    }
    // rotating instrument: point motion = p + R q, velocity by finite differences
    let inst = Instrument::new("r", box_spec(0.2, 0.1), p, None, false).unwrap();
    let q = Vector2::new(0.1, 0.05);
    let [x, v, _] = inst.point_motion(&q, 2.0);
    let e = 1e-6;
    let fd = (inst.point_motion(&q, 2.0 + e)[0] - inst.point_motion(&q, 2.0 - e)[0]) / (2.0 * e);
    assert!((x - inst.pose(2.0).apply(&q)).norm() < 1e-15);
    assert!((v - fd).norm() < 1e-8);
}

#[test]
fn projection_agrees_with_parry_off_the_boundary() {
    let shapes = [
        box_spec(0.1, 0.04),
        ShapeSpec {
            shape: ShapeKind::Ball,
            radius: Some(0.03),
            ..box_spec(1.0, 1.0)
        },
        ShapeSpec {
            shape: ShapeKind::Capsule,
            radius: Some(0.02),
            length: Some(0.05),
            ..box_spec(1.0, 1.0)
        },
    ];
    for s in shapes {
        let i = Instrument::new("s", s, Path::fixed(0.0, 0.0, 0.0), None, false).unwrap();
        for k in 0..200 {
            let a = k as f64 * 0.731;
            let r = 0.005 + 0.06 * ((k * 37 % 101) as f64 / 101.0);
            let q = Vector2::new(r * a.cos(), r * a.sin());
            let (p, n) = i.project_local(&q);
            let pp = i.project_local_parry(&q);
            // parry 0.31's projection from inside a ConvexPolygon is not the
            // nearest boundary point, so compare outside points only; inside,
            // compare with the brute-force distance to the vertices' edges
            let inside = i.contains_local(&q, 0.0);
            if inside {
                let v = &i.vertices;
                let dmin = (0..v.len())
                    .map(|k| {
                        let (c, _) = rheograsp::contact::geometry::closest_on_segment(
                            &q,
                            &v[k],
                            &v[(k + 1) % v.len()],
                        );
                        (c - q).norm()
                    })
                    .fold(f64::INFINITY, f64::min);
                assert!(((p - q).norm() - dmin).abs() < 1e-12);
                continue;
            }
            // same distance (the closest point may tie between two edges)
            assert!(
                ((p - q).norm() - (pp - q).norm()).abs() < 1e-9,
                "{q:?}: {p:?} vs parry {pp:?}"
            );
            assert!((n.norm() - 1.0).abs() < 1e-12);
            // inside test (Eq. 4.3 on the fan) agrees with the side of the boundary
            let outward = (q - p).dot(&n);
            if (q - p).norm() > 1e-9 {
                assert_eq!(inside, outward < 0.0, "{q:?}");
            }
        }
    }
}

#[test]
fn bad_instrument_input_is_rejected() {
    let e = Path::new(
        "tool",
        vec![
            Waypoint {
                t: 0.0,
                x: 0.0,
                y: 0.0,
                angle: 0.0,
            },
            Waypoint {
                t: 0.0,
                x: 1.0,
                y: 0.0,
                angle: 0.0,
            },
        ],
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("strictly increasing") && e.to_string().contains("tool"),
        "{e}"
    );
    let bowtie = ShapeSpec {
        shape: ShapeKind::Polygon,
        points: Some(vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]),
        ..box_spec(1.0, 1.0)
    };
    let e = Instrument::new("bow", bowtie, Path::fixed(0.0, 0.0, 0.0), None, false).unwrap_err();
    assert!(e.to_string().contains("self-intersecting"), "{e}");
    let concave = ShapeSpec {
        shape: ShapeKind::Polygon,
        points: Some(vec![
            [0.0, 0.0],
            [2.0, 0.0],
            [1.0, 0.5],
            [2.0, 2.0],
            [0.0, 2.0],
        ]),
        ..box_spec(1.0, 1.0)
    };
    let e = Instrument::new("cc", concave, Path::fixed(0.0, 0.0, 0.0), None, false).unwrap_err();
    assert!(e.to_string().contains("not convex"), "{e}");
    // in a scene file: the error names the file and the instrument
    let text = SMALL.replace(
        "[[0.0, 0.0, 0.026], [4.0, 0.0, 0.022], [6.0, 0.0, 0.022], [7.0, 0.0, 0.026]]",
        "[[0.0, 0.0, 0.026], [4.0, 0.0, 0.022], [3.0, 0.0, 0.022]]",
    );
    let e = scene(&text).unwrap_err();
    assert!(
        e.to_string().contains("test.toml") && e.to_string().contains("pusher"),
        "{e}"
    );
    // self-intersecting object outline
    let text = SMALL
        .replace(
            "[outline]\nkind = \"semicircle\"\nradius = 0.02\nsegments = 16",
            "",
        )
        .replace(
            "max_area = 4e-5",
            "max_area = 4e-5\noutline = [[0.0, 0.0], [0.02, 0.02], [0.02, 0.0], [0.0, 0.02]]",
        );
    let e = scene(&text).unwrap_err();
    assert!(e.to_string().contains("self-intersecting"), "{e}");
}

/// A small semicircle (R = 20 mm) pushed by a flat instrument starting 1 mm
/// above its top: 1 mm/s for 4 s (3 mm deep), held 2 s, retracted in 1 s.
const SMALL: &str = r#"
name = "small"
[object]
shape = "polygon"
thickness = 0.01
mass = 0.008
max_area = 4e-5
[outline]
kind = "semicircle"
radius = 0.02
segments = 16
[material]
preset = "sweets-1-dual"
[[instruments]]
name = "pusher"
shape = "box"
width = 0.06
height = 0.01
path = { waypoints = [[0.0, 0.0, 0.026], [4.0, 0.0, 0.022], [6.0, 0.0, 0.022], [7.0, 0.0, 0.026]] }
[scene]
duration = 10.0
dt = 0.05
dt_min = 0.05
kappa_rule = "all-lost"
[output]
sample_interval = 0.05
"#;

#[test]
fn onset_no_penetration_release_and_single_kappa_switch() {
    let s = scene(SMALL).unwrap();
    let r = run_scene(&s, |_| {}).unwrap();
    // the instrument bottom reaches the top vertex (0, R) at t* = 1 mm / 1 mm/s
    let onset = r.onset[0].expect("contact");
    assert!(
        (1.0 - 1e-9..=1.0 + 0.05 + 1e-9).contains(&onset),
        "onset {onset}"
    );
    assert!(
        r.max_penetration < 1e-9,
        "penetration {}",
        r.max_penetration
    );
    // in contact while holding, released while retracting
    let held = r.t.iter().position(|&t| (t - 5.0).abs() < 1e-9).unwrap();
    assert!(r.contact_counts[held][0] >= 3);
    let loss = r.loss[0].expect("contact lost");
    assert!(loss > 6.0 && loss < 7.0 + 1e-9, "loss {loss}");
    assert_eq!(*r.contact_counts.last().unwrap(), vec![0]);
    // kappa switches exactly once, when the last contact is lost
    assert_eq!(r.kappa_switches, 1);
    assert!((r.kappa_switch.unwrap() - loss).abs() < 1e-9);
    // pushing force is compressive during the push (instrument pushes down)
    let mid = r.t.iter().position(|&t| (t - 3.0).abs() < 1e-9).unwrap();
    assert!(r.instrument_forces[mid][0][1] < 0.0);
    let fy = r.instrument_forces[held][0][1].abs();
    // bottom reaction balances the instrument force when at rest (hold end)
    let fb = r.bottom_force[held];
    assert!(
        (fb - fy).abs() < 0.02 * fy,
        "bottom {fb} vs instrument {fy}"
    );
}

#[test]
fn fig45_contact_lost_earlier_with_switching() {
    let run = |file: &str| {
        let text = std::fs::read_to_string(file).unwrap();
        let mut cfg: SceneConfig = toml::from_str(&text).unwrap();
        cfg.object.max_area = Some(6e-5); // coarse mesh for the test
        cfg.outline.as_mut().unwrap().segments = 24;
        let s = resolve_scene(cfg, file, FsPath::new("config/scenes")).unwrap();
        run_scene(&s, |_| {}).unwrap()
    };
    let sw = run("config/scenes/fig4-5-semicircle-switching.toml");
    let no = run("config/scenes/fig4-6-semicircle-noswitch.toml");
    let (ls, ln) = (sw.loss[0].unwrap(), no.loss[0].unwrap());
    assert!(ls > 8.0 && ln > 8.0, "losses {ls} {ln}");
    assert!(ls < ln, "with switching {ls} s, without {ln} s");
    assert!(sw.kappa_switch.is_some() && no.kappa_switch.is_none());
    assert_eq!(sw.kappa_switches, 1);
}

/// A flat instrument wider than the object pushes the whole top (sweets
/// material 1, dual moduli): 1 mm in 5 s, hold 5 s, pulled back 1 mm in 1 s,
/// then 9 s of recovery.
///
/// * Push and hold: forces equal the constrained-top protocol (< 1 % of the
///   peak).
/// * Loss: for a full-top push the FE field is the unit field times the 1D
///   history, so every top node loses contact together when the retracting
///   pusher's force would turn tensile. The test predicts that instant from
///   the 1D closed form during retraction (σ_i(τ) = σ_i(t_r) e^{−τ/τ_i} −
///   c_i v_r (1 − e^{−τ/τ_i}), σ₁ = σ_1 + σ_2 − c3 v_r = 0, loading
///   viscosities) and requires the scene's loss in the step that crosses it
///   (t* ≤ loss ≤ t* + dt), not merely "during the retraction".
/// * After the loss: the bottom force is ≈ 0 (free recovery, quasi-static)
///   and the final dent of the top centre equals the 1D free recovery from
///   the last glued state (one free step with κ = +1, then κ = −1 from the
///   switch), within 0.2 %.
///
/// Catches (each tried once by breaking the code and restoring it): a sign
/// flip in the loss test of the contact rows (contact released at once:
/// the push no longer matches the protocol) and a κ switch delayed by one
/// step (final dent 0.699 vs 0.708 mm, 1.2 %, even with the
/// switch-equals-loss assertion removed).
#[test]
fn flat_instrument_reproduces_constrained_top_protocol() {
    let (w, h) = (0.058, 0.0595);
    let text = format!(
        r#"
name = "flat"
[object]
shape = "rectangle"
width = {w}
height = {h}
thickness = 0.012
mass = 0.05243
mesh = [4, 4]
[material]
preset = "sweets-1-dual"
[[instruments]]
name = "flat"
shape = "box"
width = 0.1
height = 0.01
path = {{ waypoints = [[0.0, {x}, {y0}], [5.0, {x}, {y1}], [10.0, {x}, {y1}], [11.0, {x}, {y0}]] }}
[scene]
duration = 20.0
dt = 0.1
dt_min = 0.1
[output]
sample_interval = 0.1
"#,
        x = w / 2.0,
        y0 = h + 0.005,
        y1 = h + 0.005 - 0.001
    );
    let s = scene(&text).unwrap();
    let r = run_scene(&s, |_| {}).unwrap();
    let spec = ProtocolSpec {
        push: PushMode::Top,
        push_width: None,
        velocity: 0.0002,
        displacement: None,
        t_push: 5.0,
        t_hold: 5.0,
        t_recover: 0.0,
    };
    let integ = IntegratorSettings {
        name: IntegratorKind::Implicit,
        dt: Some(0.1),
        dt_min: 0.1,
        omega: 2000.0,
    };
    let p = run_protocol(&s.model, &spec, &integ, 0.1, &[], |_| {}).unwrap();
    let peak = p.peak_bottom_force;
    assert!(peak > 0.0);
    let mut worst: f64 = 0.0;
    for (k, &t) in r.t.iter().enumerate() {
        if t > 10.0 - 1e-9 {
            break;
        }
        let j = p.t.iter().position(|&u| (u - t).abs() < 1e-9).unwrap();
        worst = worst.max((r.bottom_force[k] - p.bottom_force[j]).abs());
        // the instrument force equals the protocol's pusher force
        worst = worst.max((-r.instrument_forces[k][0][1] - p.pusher_force[j]).abs());
    }
    assert!(
        worst < 0.01 * peak,
        "worst difference {worst} N of peak {peak} N"
    );

    // predicted loss: the 1D force during retraction reaches zero
    let mat = s.model.materials[0];
    let (v, t_p, t_r, v_r, dt) = (0.0002, 5.0, 10.0, 0.001, 0.1);
    let s_r = common::branch_stresses_1d(&mat, v, t_p, t_r);
    let tau = common::retraction_loss_time_1d(&mat, s_r, v_r, 1.0).expect("loss while retracting");
    let t_pred = t_r + tau;
    let loss = r.loss[0].expect("contact lost");
    println!("loss: predicted {t_pred:.4} s, scene {loss:.4} s (dt {dt} s)");
    assert!(
        loss >= t_pred - 1e-9 && loss <= t_pred + dt + 1e-9,
        "loss {loss} s not in the step after the predicted {t_pred} s"
    );
    // every top node is released in that same step
    let top = s.model.mesh.node_set("top");
    let released: Vec<_> = r.events.iter().filter(|e| !e.3).collect();
    assert_eq!(released.len(), top.len());
    assert!(released.iter().all(|e| (e.0 - loss).abs() < 1e-9));
    assert_eq!(r.kappa_switches, 1);
    assert!((r.kappa_switch.unwrap() - loss).abs() < 1e-9);
    // after the loss: no force, and the 1D free recovery of the dent
    for (k, &t) in r.t.iter().enumerate() {
        if t > loss + dt + 1e-9 {
            assert!(r.bottom_force[k].abs() < 1e-3 * peak, "t = {t}: {}", r.bottom_force[k]);
        }
    }
    let (c_load, c_unload) = common::viscosities(&mat);
    let t_glued = loss - dt;
    let sg = common::retract_branches_1d(&mat, s_r, v_r, t_glued - t_r);
    let eg = v * t_p - v_r * (t_glued - t_r);
    let (e1, s1) = common::free_evolution_1d(&mat, eg, sg, c_load, dt);
    let (e_end, _) = common::free_evolution_1d(&mat, e1, s1, c_unload, 20.0 - loss);
    let centre = *top
        .iter()
        .min_by(|&&a, &&b| {
            let da = (s.model.mesh.nodes[a].x - w / 2.0).abs();
            let db = (s.model.mesh.nodes[b].x - w / 2.0).abs();
            da.partial_cmp(&db).unwrap()
        })
        .unwrap();
    let dent = -r.final_state.u[centre * 2 + 1];
    println!("final dent: scene {:.5} mm, 1D {:.5} mm", dent * 1e3, e_end * 1e3);
    assert!(
        (dent - e_end).abs() < 2e-3 * e_end,
        "final dent {dent} vs 1D {e_end}"
    );
}

#[test]
fn outputs_have_the_documented_keys() {
    let s = scene(SMALL).unwrap();
    let run = run_setup(s).unwrap();
    let dir = tempfile::tempdir().unwrap();
    write_scene_outputs(dir.path(), &run).unwrap();
    let sum: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("summary.json")).unwrap()).unwrap();
    assert_eq!(sum["instruments"][0]["name"], "pusher");
    assert!(sum["layers"].is_array());
    let c = &sum["contact"];
    assert!(c["max_penetration"].as_f64().unwrap() < 1e-9);
    assert!(c["kappa_switch"].as_f64().is_some());
    assert_eq!(c["per_instrument"][0]["name"], "pusher");
    assert!(c["per_instrument"][0]["onset"].as_f64().is_some());
    assert!(c["per_instrument"][0]["loss"].as_f64().is_some());
    let csv = std::fs::read_to_string(dir.path().join("instruments.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "t,pusher_x,pusher_y,pusher_angle");
    assert_eq!(lines.len(), run.result.t.len() + 1);
    // t = 2 s: y = 0.026 - 0.001 * 2
    let row: Vec<f64> = lines[41].split(',').map(|v| v.parse().unwrap()).collect();
    assert!(
        (row[0] - 2.0).abs() < 1e-9 && (row[2] - 0.024).abs() < 1e-12,
        "{row:?}"
    );
    for f in [
        "forces.csv",
        "shapes.json",
        "mesh.json",
        "forces.svg",
        "shapes.svg",
    ] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
}

#[test]
fn shipped_scenes_load() {
    for e in std::fs::read_dir("config/scenes").unwrap() {
        let p = e.unwrap().path();
        let s = load_scene(&p).unwrap_or_else(|e| panic!("{e}"));
        assert!(!s.instruments.is_empty(), "{}", p.display());
    }
}
