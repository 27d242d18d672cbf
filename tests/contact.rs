//! Instruments, contact onset / constraints / loss and κ switching (thesis 4.2).
#![allow(clippy::result_large_err)]

use nalgebra::Vector2;
use rheograsp::contact::geometry::{point_in_triangle, signed_area};
use rheograsp::contact::*;
use rheograsp::material::FiveElement;
use rheograsp::scene::*;
use rheograsp::trial::protocol::{
    run_protocol, IntegratorKind, IntegratorSettings, ProtocolSpec, PushMode,
};
use std::path::Path as FsPath;

mod common;

fn scene(text: &str) -> Result<SceneSetup, SceneError> {
    let cfg: SceneConfig = toml::from_str(text).map_err(|e| {
        SceneError::File(rheograsp::file_error::FileError::Parse {
            file: "test".into(),
            message: e.to_string(),
        })
    })?;
    resolve_scene(cfg, "test.toml", FsPath::new("config/scenes"))
}

fn box_spec(w: f64, h: f64) -> ShapeSpec {
    ShapeSpec {
        shape: InstrumentShape::Box,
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
    let p = InstrumentPath::new(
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
    let v = InstrumentPath::from_spec("v", &spec).unwrap();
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
            shape: InstrumentShape::Ball,
            radius: Some(0.03),
            ..box_spec(1.0, 1.0)
        },
        ShapeSpec {
            shape: InstrumentShape::Capsule,
            radius: Some(0.02),
            length: Some(0.05),
            ..box_spec(1.0, 1.0)
        },
    ];
    for s in shapes {
        let i = Instrument::new("s", s, InstrumentPath::fixed(0.0, 0.0, 0.0), None, false).unwrap();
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
    let e = InstrumentPath::new(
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
        shape: InstrumentShape::Polygon,
        points: Some(vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]),
        ..box_spec(1.0, 1.0)
    };
    let e = Instrument::new(
        "bow",
        bowtie,
        InstrumentPath::fixed(0.0, 0.0, 0.0),
        None,
        false,
    )
    .unwrap_err();
    assert!(e.to_string().contains("self-intersecting"), "{e}");
    let concave = ShapeSpec {
        shape: InstrumentShape::Polygon,
        points: Some(vec![
            [0.0, 0.0],
            [2.0, 0.0],
            [1.0, 0.5],
            [2.0, 2.0],
            [0.0, 2.0],
        ]),
        ..box_spec(1.0, 1.0)
    };
    let e = Instrument::new(
        "cc",
        concave,
        InstrumentPath::fixed(0.0, 0.0, 0.0),
        None,
        false,
    )
    .unwrap_err();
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
            assert!(
                r.bottom_force[k].abs() < 1e-3 * peak,
                "t = {t}: {}",
                r.bottom_force[k]
            );
        }
    }
    let e_end = common::dent_after_glued_retraction(&mat, v * t_p, s_r, v_r, t_r, loss, dt, 20.0);
    let centre = *top
        .iter()
        .min_by(|&&a, &&b| {
            let da = (s.model.mesh.nodes[a].x - w / 2.0).abs();
            let db = (s.model.mesh.nodes[b].x - w / 2.0).abs();
            da.partial_cmp(&db).unwrap()
        })
        .unwrap();
    let dent = -r.final_state.u[centre * 2 + 1];
    println!(
        "final dent: scene {:.5} mm, 1D {:.5} mm",
        dent * 1e3,
        e_end * 1e3
    );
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

/// Energy balance of every shipped 2D contact scene (flat, curved and
/// static instruments, layers, gravity; not the remeshing scene, whose mesh
/// changes mid-run): the work done on the object by the instruments (and
/// gravity) equals the energy in the Maxwell springs + what the dashpots
/// dissipated + the kinetic energy, within 1 % over the run and per phase
/// (phases between the instruments' waypoint times; 2.5 % for phases
/// shorter than 2 s, and from the end of the free sag for gravity scenes). The energy terms are
/// computed in the test from the displacement history (`energy_2d`), run
/// with uniform steps and a snapshot at every step; the reconstruction is
/// checked against the solver's final branch stresses. Catches a contact
/// force that does not do the work it reports (wrong multiplier sign or
/// lever arm), a dashpot term dropped or scaled in the step, a wrong κ.
#[test]
fn shipped_scenes_balance_energy() {
    for e in std::fs::read_dir("config/scenes").unwrap() {
        let p = e.unwrap().path();
        let mut s = load_scene(&p).unwrap_or_else(|e| panic!("{e}"));
        assert!(!s.instruments.is_empty(), "{}", p.display());
        if s.instruments.iter().any(|i| i.remesh) {
            continue;
        }
        let dur = s.settings.duration;
        let h = if dur <= 40.0 { 0.05 } else { 0.1 };
        s.settings.dt = Some(h);
        s.settings.dt_min = h;
        s.sample_interval = h;
        let n = (dur / h).round() as usize;
        s.extra_instants = (1..n).map(|k| k as f64 * h).collect();
        let r = run_scene(&s, |_| {}).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let en = energy_2d(&s, &r);
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        // the reconstruction is the solver's state
        let bmax = en.branch_max;
        let berr = en
            .branch_end
            .iter()
            .zip(&r.final_state.branch)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        println!(
            "{name}: branch reconstruction error {:.2e} of the largest",
            berr / bmax
        );
        assert!(
            berr <= 1e-8 * bmax,
            "{name}: branch reconstruction off by {berr} of {bmax}"
        );
        let last = en.t.len() - 1;
        assert!(
            (en.t[last] - dur).abs() < 1e-9,
            "{name}: history ends at {}",
            en.t[last]
        );
        let series = en.series();
        let bal = |k: usize| series.balance(k);
        // with gravity the object first sags freely onto its support before
        // any instrument moves; backward Euler damps that free dynamics
        // numerically (energy the model's dashpots do not see), so the
        // balance is taken from the end of that first phase
        let first_move = s
            .instruments
            .iter()
            .flat_map(|i| i.path.waypoints.iter().map(|w| w.t))
            .filter(|&t| t > 0.0)
            .fold(f64::INFINITY, f64::min);
        let k_start = if s.model.options.gravity > 0.0 {
            en.t.iter().position(|&t| t >= first_move - 1e-9).unwrap()
        } else {
            0
        };
        let scale = en.work[last]
            .abs()
            .max(en.dissipated[last])
            .max(en.work_gravity[last].abs());
        println!(
            "{name}: W {:.4e} J, W_g {:.4e} J, spring {:.4e} J, dissipated {:.4e} J, kinetic {:.1e} J, imbalance {:.2e} (from t = {} s)",
            en.work[last], en.work_gravity[last], en.spring[last], en.dissipated[last], en.kinetic[last],
            (bal(last) - bal(k_start)) / scale, en.t[k_start]
        );
        assert!(scale > 0.0);
        assert!(
            (bal(last) - bal(k_start)).abs() <= 0.01 * scale,
            "{name}: imbalance {:.3e} of {scale:.3e} J",
            bal(last) - bal(k_start)
        );
        // per phase
        let mut cuts: Vec<f64> = s
            .instruments
            .iter()
            .flat_map(|i| i.path.waypoints.iter().map(|w| w.t))
            .filter(|&t| t > 0.0 && t < dur)
            .collect();
        cuts.push(dur);
        cuts.sort_by(|a, b| a.partial_cmp(b).unwrap());
        cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        for ph in series.phases(&cuts, k_start) {
            let (imb, phase_scale) = (ph.imbalance, ph.scale);
            println!(
                "  phase {:.2}–{:.2} s: imbalance {:.2e} of {phase_scale:.3e} J",
                ph.t0,
                ph.t1,
                imb / phase_scale.max(1e-300)
            );
            // 1 % per phase; 2.5 % for phases shorter than 2 s (a 1 s
            // retraction is 10 steps on the long scenes' 0.1 s step, where
            // the contact loss inside a step costs up to 1.1 %)
            let tol = if ph.t1 - ph.t0 < 2.0 - 1e-9 {
                0.025
            } else {
                0.01
            };
            assert!(
                imb.abs() <= tol * phase_scale.max(1e-3 * scale),
                "{name}, phase {}–{} s: imbalance {imb:.3e} of {phase_scale:.3e} J",
                ph.t0,
                ph.t1
            );
        }
    }
}

/// Energy terms of a 2D scene run, computed here from the displacement
/// history (one snapshot per step) and the reference geometry.
struct Energy2d {
    /// Step end times.
    t: Vec<f64>,
    /// Work done on the object by the instruments up to t (J), trapezoid of
    /// F·Δp + M Δθ with the reported forces and poses.
    work: Vec<f64>,
    /// Work of gravity up to t (J).
    work_gravity: Vec<f64>,
    /// Elastic energy in the Maxwell springs at t (J).
    spring: Vec<f64>,
    /// Energy dissipated by the Maxwell dashpots and the dashpot c3 up to t (J).
    dissipated: Vec<f64>,
    /// Kinetic energy at t (J), lumped mass, v = Δu/h (backward Euler).
    kinetic: Vec<f64>,
    /// Branch stresses at the end, reconstructed ((e*2+i)*3+k).
    branch_end: Vec<f64>,
    /// Largest |branch stress component| over the run (Pa).
    branch_max: f64,
}

impl Energy2d {
    fn series(&self) -> common::EnergySeries<'_> {
        common::EnergySeries {
            t: &self.t,
            work: &self.work,
            work_gravity: &self.work_gravity,
            spring: &self.spring,
            dissipated: &self.dissipated,
            kinetic: &self.kinetic,
        }
    }
}

/// Reconstructs the energies of a scene run whose steps all end on its
/// snapshots. Per element (reference triangle, Cauchy strain, plane strain
/// D̂ of Eq. 3.3 from γ, Voigt with engineering shear, volume A·T):
/// ε = B u; over a step the strain is linear in time (the implicit step's
/// assumption), so each Maxwell branch σ̇ + σ/τ = E D̂ ε̇ has the exact
/// solution σ(s) = e^{−s/τ} σ_n + E τ (1 − e^{−s/τ}) D̂ ε̇; the spring
/// stores ½ σᵀ(E D̂)⁻¹σ and the dashpot dissipates σᵀ(c D̂)⁻¹σ (integrated
/// by Simpson's rule on 8 intervals); the dashpot c3 dissipates
/// c3 ε̇ᵀ D̂ ε̇ h. κ is +1 for the steps up to the reported switch and −1
/// after it.
#[allow(clippy::needless_range_loop)]
fn energy_2d(setup: &SceneSetup, r: &SceneResult) -> Energy2d {
    let model = &setup.model;
    let mesh = &model.mesh;
    let th = model.options.thickness;
    let n = mesh.n_nodes();
    // displacement history at every step end
    let mut t = vec![0.0];
    let mut us: Vec<Vec<f64>> = vec![vec![0.0; 2 * n]];
    for s in &r.snapshots {
        if s.t > *t.last().unwrap() + 1e-9 {
            t.push(s.t);
            us.push(
                (0..n)
                    .flat_map(|a| {
                        [
                            s.positions[a][0] - mesh.nodes[a].x,
                            s.positions[a][1] - mesh.nodes[a].y,
                        ]
                    })
                    .collect(),
            );
        }
    }
    // element data
    struct El {
        ids: [usize; 3],
        b: [[f64; 6]; 3],
        vol: f64,
        d: [[f64; 3]; 3],
        m: FiveElement,
    }
    let els: Vec<El> = mesh
        .element_iter()
        .enumerate()
        .map(|(e, ids)| {
            let x = [0, 1, 2].map(|a| mesh.nodes[ids[a]]);
            let area = 0.5
                * ((x[1].x - x[0].x) * (x[2].y - x[0].y) - (x[2].x - x[0].x) * (x[1].y - x[0].y));
            let mut b = [[0.0; 6]; 3];
            for a in 0..3 {
                let (j, k) = ((a + 1) % 3, (a + 2) % 3);
                let by = (x[j].y - x[k].y) / (2.0 * area);
                let cx = (x[k].x - x[j].x) / (2.0 * area);
                b[0][2 * a] = by;
                b[1][2 * a + 1] = cx;
                b[2][2 * a] = cx;
                b[2][2 * a + 1] = by;
            }
            let m = model.materials[mesh.regions[e]];
            let g = m.gamma;
            let lam = g / ((1.0 + g) * (1.0 - 2.0 * g));
            let mu = 1.0 / (2.0 * (1.0 + g));
            let d = [
                [lam + 2.0 * mu, lam, 0.0],
                [lam, lam + 2.0 * mu, 0.0],
                [0.0, 0.0, mu],
            ];
            El {
                ids: [ids[0], ids[1], ids[2]],
                b,
                vol: area * th,
                d,
                m,
            }
        })
        .collect();
    let mv = |d: &[[f64; 3]; 3], x: &[f64; 3]| -> [f64; 3] {
        [0, 1, 2].map(|i| d[i][0] * x[0] + d[i][1] * x[1] + d[i][2] * x[2])
    };
    let dot = |a: &[f64; 3], b: &[f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    // D̂⁻¹ per element: σᵀ D̂⁻¹ σ via solving (closed form of the block)
    let dinv = |d: &[[f64; 3]; 3], s: &[f64; 3]| -> [f64; 3] {
        let det = d[0][0] * d[1][1] - d[0][1] * d[1][0];
        [
            (d[1][1] * s[0] - d[0][1] * s[1]) / det,
            (-d[1][0] * s[0] + d[0][0] * s[1]) / det,
            s[2] / d[2][2],
        ]
    };
    // lumped mass
    let mut mass = vec![0.0; n];
    for (e, el) in els.iter().enumerate() {
        let rho = model.densities[mesh.regions[e]];
        for &a in &el.ids {
            mass[a] += rho * el.vol / 3.0;
        }
    }
    let g = model.options.gravity;
    let ne = els.len();
    let mut sig = vec![[[0.0f64; 3]; 2]; ne];
    let mut out = Energy2d {
        t: t.clone(),
        work: vec![0.0],
        work_gravity: vec![0.0],
        spring: vec![0.0],
        dissipated: vec![0.0],
        kinetic: vec![0.0],
        branch_end: Vec::new(),
        branch_max: 0.0,
    };
    // sample index of each step end (samples every step)
    let sample_of = |tt: f64| {
        r.t.iter()
            .position(|&s| (s - tt).abs() < 1e-9)
            .unwrap_or_else(|| panic!("no sample at t = {tt}"))
    };
    let switch = r.kappa_switch.unwrap_or(f64::INFINITY);
    for step in 1..t.len() {
        let h = t[step] - t[step - 1];
        let unloading = t[step - 1] >= switch - 1e-9;
        let (u0, u1) = (&us[step - 1], &us[step]);
        let mut dis = 0.0;
        let mut spring = 0.0;
        for (e, el) in els.iter().enumerate() {
            let mut de = [0.0; 3];
            for i in 0..3 {
                for (a, &node) in el.ids.iter().enumerate() {
                    for k in 0..2 {
                        de[i] += el.b[i][2 * a + k] * (u1[2 * node + k] - u0[2 * node + k]);
                    }
                }
            }
            let rate = de.map(|x| x / h);
            let drate = mv(&el.d, &rate);
            let es = [el.m.E1, el.m.E2];
            let cs = if unloading {
                [el.m.c1 - el.m.alpha1, el.m.c2 - el.m.alpha2]
            } else {
                [el.m.c1 + el.m.alpha1, el.m.c2 + el.m.alpha2]
            };
            for i in 0..2 {
                let tau = cs[i] / es[i];
                let s0 = sig[e][i];
                let at = |s: f64| -> [f64; 3] {
                    let x = (-s / tau).exp();
                    [0, 1, 2].map(|k| x * s0[k] + es[i] * tau * (1.0 - x) * drate[k])
                };
                // Simpson, 8 intervals
                let m = 8;
                let mut acc = 0.0;
                for j in 0..=m {
                    let s = at(h * j as f64 / m as f64);
                    let w = if j == 0 || j == m {
                        1.0
                    } else if j % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    acc += w * dot(&s, &dinv(&el.d, &s)) / cs[i];
                }
                dis += acc * h / (3.0 * m as f64) * el.vol;
                sig[e][i] = at(h);
                out.branch_max = sig[e][i].iter().fold(out.branch_max, |m, x| m.max(x.abs()));
                spring += 0.5 * dot(&sig[e][i], &dinv(&el.d, &sig[e][i])) / es[i] * el.vol;
            }
            dis += el.m.c3 * dot(&rate, &drate) * h * el.vol;
        }
        let mut kin = 0.0;
        let mut wg = 0.0;
        for a in 0..n {
            let vx = (u1[2 * a] - u0[2 * a]) / h;
            let vy = (u1[2 * a + 1] - u0[2 * a + 1]) / h;
            kin += 0.5 * mass[a] * (vx * vx + vy * vy);
            wg += -mass[a] * g * (u1[2 * a + 1] - u0[2 * a + 1]);
        }
        let (k0, k1) = (sample_of(t[step - 1]), sample_of(t[step]));
        let mut w = 0.0;
        for i in 0..setup.instruments.len() {
            let (f0, f1) = (&r.instrument_forces[k0][i], &r.instrument_forces[k1][i]);
            let (p0, p1) = (&r.poses[k0][i], &r.poses[k1][i]);
            for c in 0..3 {
                w += 0.5 * (f0[c] + f1[c]) * (p1[c] - p0[c]);
            }
        }
        out.work.push(out.work[step - 1] + w);
        out.work_gravity.push(out.work_gravity[step - 1] + wg);
        out.dissipated.push(out.dissipated[step - 1] + dis);
        out.spring.push(spring);
        out.kinetic.push(kin);
    }
    out.branch_end = sig.iter().flat_map(|s| [s[0], s[1]]).flatten().collect();
    out
}
