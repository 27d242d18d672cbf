//! 3D contact: signed-volume test, instruments, scene driver.

use nalgebra::{Matrix3, Vector3};
use rheograsp::contact::geometry3d::{closest_on_triangle, point_in_tetrahedron, signed_volume};
use rheograsp::contact::instrument3d::{
    Instrument3, InstrumentPath3, InstrumentShape3, ShapeSpec3, Waypoint3,
};
use rheograsp::fem::{FeModel, ModelOptions};
use rheograsp::material::MaterialPresets;
use rheograsp::mesh::box3d::box_tets;
use rheograsp::scene::run3d::{
    is_scene3d_file, load_scene3d, run_scene3d, run_scene3d_file, write_scene3d_outputs,
    Scene3dSetup,
};
use rheograsp::scene::SceneSettings;
use rheograsp::trial::protocol::{
    run_protocol, IntegratorKind, IntegratorSettings, ProtocolSpec, PushMode,
};

mod common;

/// Deterministic pseudo-random numbers in [-1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn v(&mut self, s: f64) -> Vector3<f64> {
        Vector3::new(self.next() * s, self.next() * s, self.next() * s)
    }
}

fn wp(t: f64, p: [f64; 3]) -> Waypoint3 {
    Waypoint3 { t, p, r: [0.0; 3] }
}

fn boxed(name: &str, size: [f64; 3], path: Vec<Waypoint3>) -> Instrument3 {
    let spec = ShapeSpec3 {
        shape: InstrumentShape3::Box,
        size: Some(size),
        radius: None,
        points: None,
        segments: 24,
    };
    Instrument3::new(name, spec, InstrumentPath3::new(name, path).unwrap(), None).unwrap()
}

#[test]
fn signed_volume_and_tetrahedron_test_match_barycentric() {
    let a = Vector3::new(0.0, 0.0, 0.0);
    let b = Vector3::new(1.0, 0.0, 0.0);
    let c = Vector3::new(0.0, 1.0, 0.0);
    let d = Vector3::new(0.0, 0.0, 1.0);
    assert!((signed_volume(&a, &b, &c, &d) - 1.0 / 6.0).abs() < 1e-15);
    assert!((signed_volume(&a, &c, &b, &d) + 1.0 / 6.0).abs() < 1e-15);
    let mut rng = Lcg(7);
    let (mut ins, mut outs) = (0, 0);
    for _ in 0..2000 {
        let t = [rng.v(1.0), rng.v(1.0), rng.v(1.0), rng.v(1.0)];
        let p = rng.v(1.0);
        // independent: barycentric coordinates from a 3x3 solve
        let m = Matrix3::from_columns(&[t[1] - t[0], t[2] - t[0], t[3] - t[0]]);
        let Some(inv) = m.try_inverse() else { continue };
        let l = inv * (p - t[0]);
        let bary = [1.0 - l.sum(), l.x, l.y, l.z];
        let inside = bary.iter().all(|&w| w >= 0.0);
        if bary.iter().any(|w| w.abs() < 1e-9) {
            continue;
        }
        // both orientations
        assert_eq!(
            point_in_tetrahedron(&p, &t[0], &t[1], &t[2], &t[3], 0.0),
            inside
        );
        assert_eq!(
            point_in_tetrahedron(&p, &t[0], &t[2], &t[1], &t[3], 0.0),
            inside
        );
        if inside {
            ins += 1
        } else {
            outs += 1
        }
    }
    assert!(ins > 20 && outs > 200);
}

#[test]
fn closest_on_triangle_is_the_minimum() {
    let mut rng = Lcg(3);
    for _ in 0..200 {
        let (a, b, c, p) = (rng.v(1.0), rng.v(1.0), rng.v(1.0), rng.v(2.0));
        let q = closest_on_triangle(&p, &a, &b, &c);
        let dq = (q - p).norm();
        // brute force over a barycentric grid
        let n = 60;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                let x = a + (b - a) * s + (c - a) * t;
                best = best.min((x - p).norm());
            }
        }
        assert!(dq <= best + 1e-12, "{dq} > {best}");
        assert!(dq >= best - 0.05 * (b - a).norm().max((c - a).norm()));
    }
}

fn shapes() -> Vec<Instrument3> {
    let st = InstrumentPath3::new("s", vec![wp(0.0, [0.0; 3])]).unwrap();
    let mk = |shape, size, radius, points| ShapeSpec3 {
        shape,
        size,
        radius,
        points,
        segments: 16,
    };
    vec![
        Instrument3::new(
            "box",
            mk(InstrumentShape3::Box, Some([0.3, 0.2, 0.1]), None, None),
            st.clone(),
            None,
        )
        .unwrap(),
        Instrument3::new(
            "ball",
            mk(InstrumentShape3::Ball, None, Some(0.15), None),
            st.clone(),
            None,
        )
        .unwrap(),
        Instrument3::new(
            "hull",
            mk(
                InstrumentShape3::Hull,
                None,
                None,
                Some(vec![
                    [0.0, 0.0, 0.0],
                    [0.2, 0.0, 0.0],
                    [0.0, 0.2, 0.0],
                    [0.0, 0.0, 0.2],
                    [0.05, 0.05, 0.05], // interior, dropped by the hull
                    [0.15, 0.15, 0.1],
                ]),
            ),
            st,
            None,
        )
        .unwrap(),
    ]
}

#[test]
fn signed_volume_inside_test_agrees_with_parry_and_projection() {
    let mut rng = Lcg(11);
    for inst in shapes() {
        let mut n_in = 0;
        for _ in 0..3000 {
            let q = rng.v(0.2);
            let ours = inst.contains_local(&q, 0.0);
            let parry = inst.contains_local_parry(&q);
            let (pb, _) = inst.project_local(&q);
            let dist = (pb - q).norm();
            if dist < 1e-9 {
                continue; // on the boundary: either answer is fine
            }
            assert_eq!(ours, parry, "{} at {q:?}", inst.name);
            if ours {
                n_in += 1;
            } else {
                // outside: parry's projection is the nearest boundary point
                let pp = inst.project_local_parry(&q);
                assert!((pp - pb).norm() < 1e-9, "{}: {pp:?} vs {pb:?}", inst.name);
            }
        }
        assert!(n_in > 50, "{}: {n_in}", inst.name);
    }
    // box: nearest-face distance in closed form for inside points
    let bx = &shapes()[0];
    let h = [0.15, 0.1, 0.05];
    for _ in 0..500 {
        let q = Vector3::new(rng.next() * 0.15, rng.next() * 0.1, rng.next() * 0.05);
        let d = (0..3)
            .map(|k| h[k] - q[k].abs())
            .fold(f64::INFINITY, f64::min);
        let (pb, n) = bx.project_local(&q);
        assert!(((pb - q).norm() - d).abs() < 1e-12);
        assert!((n.norm() - 1.0).abs() < 1e-12 && n.dot(&(pb - q)) > -1e-15);
    }
}

#[test]
fn non_increasing_path_times_are_rejected() {
    assert!(InstrumentPath3::new(
        "a",
        vec![wp(0.0, [0.0; 3]), wp(1.0, [0.0; 3]), wp(1.0, [1.0; 3])]
    )
    .is_err());
    let e = InstrumentPath3::new("a", vec![wp(1.0, [0.0; 3]), wp(0.5, [0.0; 3])]).unwrap_err();
    assert!(e.to_string().contains("path.waypoints[1]"), "{e}");
    assert!(InstrumentPath3::new("a", vec![]).is_err());
    assert!(InstrumentPath3::new("a", vec![wp(0.0, [f64::NAN, 0.0, 0.0])]).is_err());
    // through a scene file
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bad.toml");
    std::fs::write(
        &f,
        r#"dimension = 3
name = "bad"
[object]
width = 0.02
thickness = 0.01
height = 0.02
mesh = [2, 1, 2]
[material]
preset = "sweets-1-dual"
[[instruments]]
name = "p"
shape = "box"
size = [0.04, 0.04, 0.01]
path = { waypoints = [[0.0, 0.01, 0.005, 0.025], [2.0, 0.01, 0.005, 0.02], [1.0, 0.01, 0.005, 0.02]] }
[scene]
duration = 3.0
"#,
    )
    .unwrap();
    assert!(is_scene3d_file(&f).unwrap());
    let e = load_scene3d(&f).unwrap_err().to_string();
    assert!(
        e.contains("bad.toml") && e.contains("path.waypoints[2]"),
        "{e}"
    );
}

#[test]
fn path_motion_rates() {
    // translation + rotation about z: rates against the analytic ones
    let p = InstrumentPath3::new(
        "r",
        vec![
            Waypoint3 {
                t: 0.0,
                p: [0.0; 3],
                r: [0.0; 3],
            },
            Waypoint3 {
                t: 2.0,
                p: [0.2, 0.0, -0.1],
                r: [0.0, 0.0, 1.0],
            },
        ],
    )
    .unwrap();
    let q = Vector3::new(0.1, 0.0, 0.0);
    let t = 0.7;
    let [x, v, a] = p.point_motion(&q, t);
    let th = 0.5 * t;
    let (s, c) = th.sin_cos();
    assert!((x - Vector3::new(0.1 * t + 0.1 * c, 0.1 * s, -0.05 * t)).norm() < 1e-12);
    assert!((v - Vector3::new(0.1 - 0.05 * s, 0.05 * c, -0.05)).norm() < 1e-7);
    assert!((a - Vector3::new(-0.025 * c, -0.025 * s, 0.0)).norm() < 1e-3);
    assert!(p.point_motion(&q, 3.0)[1].norm() == 0.0);
}

fn slab(nx: usize, ny: usize, nz: usize) -> FeModel<3> {
    let mesh = box_tets(0.02, 0.01, 0.02, nx, ny, nz).unwrap();
    let p = MaterialPresets::shipped()
        .get("sweets-1-dual")
        .unwrap()
        .params;
    FeModel::new(mesh, vec![p], vec![1200.0], ModelOptions::default()).unwrap()
}

/// A box wider than the slab pushes its whole top (2 mm in 2 s, hold 2 s,
/// pulled back to the start in 2 s, recovery to 14 s): forces equal the constrained-top protocol
/// (< 1 % of the peak); the loss is predicted independently from the 1D
/// closed form during retraction (the instant the pusher's force would turn
/// tensile) and must fall in the step crossing it, all top nodes together;
/// after it the bottom force vanishes and the final dent is the 1D free
/// recovery from the last glued state (0.2 %). Catches (tried once) a
/// flipped sign in the loss test of the contact rows and a κ switch delayed
/// by one step (dent 1.023 vs 1.035 mm, 1.1 %).
#[test]
fn flat_box_push_reproduces_constrained_top_protocol() {
    let model = slab(2, 1, 2);
    let (v, tp, th, dt) = (0.001, 2.0, 2.0, 0.1);
    let spec = ProtocolSpec {
        push: PushMode::Top,
        push_width: None,
        velocity: v,
        displacement: None,
        t_push: tp,
        t_hold: th,
        t_recover: 1.0,
    };
    let integ = IntegratorSettings {
        name: IntegratorKind::Implicit,
        dt: Some(dt),
        dt_min: dt,
        omega: 2000.0,
    };
    let pr = run_protocol(&model, &spec, &integ, dt, &[], |_| {}).unwrap();
    // box 3x larger than the slab in x, y; its bottom face on the top at t = 0
    let c = [0.01, 0.005, 0.02 + 0.005];
    let inst = boxed(
        "pusher",
        [0.06, 0.03, 0.01],
        vec![
            wp(0.0, c),
            wp(tp, [c[0], c[1], c[2] - v * tp]),
            wp(tp + th, [c[0], c[1], c[2] - v * tp]),
            wp(tp + th + 2.0, c),
        ],
    );
    let settings = SceneSettings {
        duration: tp + th + 10.0, // recovery long enough to settle (τ_unload ≤ 1.4 s)
        dt: Some(dt),
        dt_min: dt,
        ..Default::default()
    };
    let setup = Scene3dSetup::new(model.clone(), vec![inst], settings, dt);
    let r = run_scene3d(&setup, |_| {}).unwrap();
    let peak = pr.peak_bottom_force;
    assert!(peak > 0.0);
    let mut compared = 0;
    for (k, &t) in r.t.iter().enumerate() {
        if t > tp + th + 1e-9 {
            break;
        }
        let j = pr.t.iter().position(|&s| (s - t).abs() < 1e-9).unwrap();
        let fz = -r.instrument_forces[k][0][2];
        assert!(
            (r.bottom_force[k] - pr.bottom_force[j]).abs() <= 0.01 * peak,
            "t={t}: {} vs {}",
            r.bottom_force[k],
            pr.bottom_force[j]
        );
        assert!(
            (fz - pr.pusher_force[j]).abs() <= 0.01 * peak,
            "t={t}: {fz} vs {}",
            pr.pusher_force[j]
        );
        // all top nodes in contact after the first step
        if t > 0.0 {
            assert_eq!(r.contact_counts[k][0], model.mesh.node_set("top").len());
        }
        compared += 1;
    }
    assert!(compared >= 40);
    eprintln!(
        "flat push: peak {peak} N, worst |dF_bottom| / peak = {:.2e}",
        r.t.iter()
            .zip(&r.bottom_force)
            .filter(|(t, _)| **t <= tp + th + 1e-9)
            .map(|(t, f)| {
                let j = pr.t.iter().position(|&s| (s - t).abs() < 1e-9).unwrap();
                (f - pr.bottom_force[j]).abs() / peak
            })
            .fold(0.0, f64::max)
    );
    // onset in the first step; kappa once
    assert!(r.onset[0].unwrap() <= dt + 1e-12);
    // loss: predicted from the 1D closed form during retraction (the pusher
    // force would turn tensile: σ_1 + σ_2 − c3 v_r = 0), scene loss in the
    // step that crosses it
    let mat = model.materials[0];
    let t_r = tp + th;
    let v_r = v * tp / 2.0;
    let s_r = common::branch_stresses_1d(&mat, v, tp, t_r);
    let tau = common::retraction_loss_time_1d(&mat, s_r, v_r, 2.0).expect("loss while retracting");
    let t_pred = t_r + tau;
    let loss = r.loss[0].unwrap();
    eprintln!("3D flat: loss predicted {t_pred:.4} s, scene {loss:.4} s (dt {dt} s)");
    assert!(
        loss >= t_pred - 1e-9 && loss <= t_pred + dt + 1e-9,
        "loss {loss} s not in the step after the predicted {t_pred} s"
    );
    let top = model.mesh.node_set("top");
    let released: Vec<_> = r.events.iter().filter(|e| !e.3).collect();
    assert_eq!(released.len(), top.len());
    assert!(released.iter().all(|e| (e.0 - loss).abs() < 1e-9));
    assert_eq!(r.kappa_switches, 1);
    assert!((r.kappa_switch.unwrap() - loss).abs() < 1e-12);
    assert_eq!(*r.contact_counts.last().unwrap(), vec![0]);
    assert!(r.max_penetration < 1e-12, "{}", r.max_penetration);
    // after the loss: no bottom force, and the dent of the top centre is the
    // 1D free recovery from the last glued state (one free step with
    // κ = +1, then κ = −1 from the switch)
    for (k, &t) in r.t.iter().enumerate() {
        if t > loss + dt + 1e-9 {
            assert!(
                r.bottom_force[k].abs() < 1e-3 * peak,
                "t = {t}: {}",
                r.bottom_force[k]
            );
        }
    }
    let e_end = common::dent_after_glued_retraction(
        &mat,
        v * tp,
        s_r,
        v_r,
        t_r,
        loss,
        dt,
        setup.settings.duration,
    );
    let centre = top
        .iter()
        .copied()
        .find(|&n| (model.mesh.nodes[n] - Vector3::new(0.01, 0.0, 0.02)).norm() < 1e-12)
        .unwrap();
    let dent = -r.final_state.u[centre * 3 + 2];
    eprintln!(
        "3D flat: final dent {:.5} mm, 1D {:.5} mm",
        dent * 1e3,
        e_end * 1e3
    );
    assert!(
        (dent - e_end).abs() < 2e-3 * e_end,
        "final dent {dent} vs 1D {e_end}"
    );
}

fn ball_setup(offset: Vector3<f64>) -> Scene3dSetup {
    // ball of radius 6 mm, 1 mm above the top centre, down 1 mm/s for 3 s
    // (2 mm deep), hold 1 s, up 4 mm/s for 1 s, 1 s more
    let model = slab(8, 4, 2);
    let r = 0.006;
    let c = Vector3::new(0.01, 0.005, 0.02 + r + 0.001) + offset;
    let pts = |z: f64| [c.x, c.y, z];
    let spec = ShapeSpec3 {
        shape: InstrumentShape3::Ball,
        size: None,
        radius: Some(r),
        points: None,
        segments: 16,
    };
    let spec = if offset == Vector3::zeros() {
        spec
    } else {
        // same solid as a hull of shifted points (reference point moved by offset)
        let b = Instrument3::new(
            "b",
            spec,
            InstrumentPath3::new("b", vec![wp(0.0, [0.0; 3])]).unwrap(),
            None,
        )
        .unwrap();
        ShapeSpec3 {
            shape: InstrumentShape3::Hull,
            size: None,
            radius: None,
            points: Some(b.vertices.iter().map(|q| (q - offset).into()).collect()),
            segments: 16,
        }
    };
    let path = InstrumentPath3::new(
        "ball",
        vec![
            wp(0.0, pts(c.z)),
            wp(3.0, pts(c.z - 0.003)),
            wp(4.0, pts(c.z - 0.003)),
            wp(5.0, pts(c.z + 0.001)),
        ],
    )
    .unwrap();
    let inst = Instrument3::new("ball", spec, path, None).unwrap();
    let settings = SceneSettings {
        duration: 6.0,
        dt: Some(0.05),
        ..Default::default()
    };
    Scene3dSetup::new(model, vec![inst], settings, 0.05)
}

#[test]
fn ball_onset_penetration_release_kappa_and_torque() {
    let setup = ball_setup(Vector3::zeros());
    let r = run_scene3d(&setup, |_| {}).unwrap();
    // the pole reaches the top-centre node at t* = 1 s
    let on = r.onset[0].unwrap();
    assert!((1.0 - 1e-9..=1.0 + 0.05 + 1e-9).contains(&on), "onset {on}");
    let centre = setup
        .model
        .mesh
        .node_set("top")
        .iter()
        .copied()
        .find(|&n| (setup.model.mesh.nodes[n] - Vector3::new(0.01, 0.005, 0.02)).norm() < 1e-12)
        .unwrap();
    let first = r.events.iter().find(|e| e.3).unwrap();
    assert_eq!(first.1, centre);
    // stated tolerance: no node deeper than 1 µm (0.05 % of the 2 mm indentation)
    assert!(r.max_penetration < 1e-6, "{}", r.max_penetration);
    let peak = r
        .instrument_forces
        .iter()
        .map(|f| -f[0][2])
        .fold(0.0, f64::max);
    assert!(peak > 0.0);
    // more than one node touched at depth
    assert!(r.contact_counts.iter().map(|c| c[0]).max().unwrap() > 1);
    let loss = r.loss[0].unwrap();
    eprintln!(
        "ball: onset {on} s, loss {loss} s, max penetration {} m, peak {peak} N, max contacts {}",
        r.max_penetration,
        r.contact_counts.iter().map(|c| c[0]).max().unwrap()
    );
    assert!(loss > 4.0 && loss <= 5.0 + 1e-9, "loss {loss}");
    assert_eq!(r.kappa_switches, 1);
    assert!((r.kappa_switch.unwrap() - loss).abs() < 1e-12);
    assert_eq!(r.final_state.kappa, rheograsp::material::Kappa::Unloading);
    // quasi-static balance: instrument force + bottom reaction ≈ 0 (z)
    for (k, f) in r.instrument_forces.iter().enumerate() {
        assert!(
            (f[0][2] + r.bottom_force[k]).abs() <= 2e-3 * peak,
            "t={}",
            r.t[k]
        );
    }
    // torque about a shifted reference point: M' = M - a x F
    let a = Vector3::new(0.003, -0.002, 0.004);
    let r2 = run_scene3d(&ball_setup(a), |_| {}).unwrap();
    assert_eq!(r2.t.len(), r.t.len());
    let mut checked = 0;
    for (f1, f2) in r.instrument_forces.iter().zip(&r2.instrument_forces) {
        let (f1, f2) = (&f1[0], &f2[0]);
        let fv = Vector3::new(f1[0], f1[1], f1[2]);
        let m1 = Vector3::new(f1[3], f1[4], f1[5]);
        let m2 = Vector3::new(f2[3], f2[4], f2[5]);
        assert!((Vector3::new(f2[0], f2[1], f2[2]) - fv).norm() <= 1e-6 * peak);
        assert!((m2 - (m1 - a.cross(&fv))).norm() <= 1e-6 * peak * 0.01);
        if fv.norm() > 0.1 * peak {
            checked += 1;
        }
    }
    assert!(checked > 10);
}

#[test]
fn shipped_scenes_load_and_one_runs_with_outputs() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenes3d");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            assert!(is_scene3d_file(&p).unwrap(), "{}", p.display());
            load_scene3d(&p).unwrap();
            n += 1;
        }
    }
    assert!(n >= 2);
    let file = dir.join("ball-press-slab.toml");
    let run = run_scene3d_file(&file).unwrap();
    // the onset, predicted from the file's geometry: the ball's lowest
    // point z_c(t) − R (first path segment, linear) reaches the slab's top
    let cfg: toml::Table = toml::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let inst = &cfg["instruments"].as_array().unwrap()[0];
    let radius = inst["radius"].as_float().unwrap();
    let wps = inst["path"]["waypoints"].as_array().unwrap();
    let wp = |i: usize, k: usize| wps[i].as_array().unwrap()[k].as_float().unwrap();
    let top = cfg["object"]["height"].as_float().unwrap();
    let (t0, z0, t1, z1) = (wp(0, 0), wp(0, 3), wp(1, 0), wp(1, 3));
    let t_touch = t0 + (z0 - radius - top) / (z0 - z1) * (t1 - t0);
    let dt = cfg["scene"]["dt"].as_float().unwrap();
    let on = run.result.onset[0].unwrap();
    eprintln!("ball-press-slab: onset {on} s, predicted {t_touch} s");
    assert!(
        on >= t_touch - 1e-9 && on < t_touch + dt + 1e-9,
        "onset {on} s, predicted {t_touch} s (step {dt} s)"
    );
    // nothing sinks into the ball (1 µm) and the slab is in quasi-static
    // balance: ball force + bottom reaction ≈ 0 along z (0.2 % of the peak)
    let r = &run.result;
    assert!(r.max_penetration < 1e-6, "{}", r.max_penetration);
    let peak = r
        .instrument_forces
        .iter()
        .map(|f| f[0][2].abs())
        .fold(0.0, f64::max);
    assert!(peak > 0.0);
    for (k, f) in r.instrument_forces.iter().enumerate() {
        assert!(
            (f[0][2] + r.bottom_force[k]).abs() <= 2e-3 * peak,
            "t = {}: ball {} N, bottom {} N",
            r.t[k],
            f[0][2],
            r.bottom_force[k]
        );
    }
    eprintln!("ball-press-slab: {}", run.summary["contact"]);
    eprintln!("ball-press-slab wall {} s", run.result.wall_time);
    let out = tempfile::tempdir().unwrap();
    let files = write_scene3d_outputs(out.path(), &run).unwrap();
    for f in [
        "summary.json",
        "forces.csv",
        "instruments.csv",
        "object.pvd",
    ] {
        assert!(files.iter().any(|p| p.ends_with(f)), "{f}");
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["dimension"], 3);
    // 2D scene files are not 3D
    let two = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenes");
    let first2d = std::fs::read_dir(two)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "toml"))
        .unwrap();
    assert!(!is_scene3d_file(&first2d).unwrap());
}

/// The shipped sweets-1 box push against the constrained-top protocol on
/// the same model (about 1 s).
#[test]
fn shipped_box_push_matches_protocol() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenes3d");
    let run = run_scene3d_file(&dir.join("box-push-sweets1-slab.toml")).unwrap();
    let r = &run.result;
    let spec = ProtocolSpec {
        push: PushMode::Top,
        push_width: None,
        velocity: 0.0002,
        displacement: None,
        t_push: 28.87,
        t_hold: 182.06,
        t_recover: 40.0,
    };
    let pr = run_protocol(
        &run.setup.model,
        &spec,
        &IntegratorSettings::default(),
        0.5,
        &[],
        |_| {},
    )
    .unwrap();
    let peak = pr.peak_bottom_force;
    let mut worst: f64 = 0.0;
    for (k, &t) in r.t.iter().enumerate() {
        if t > 210.93 {
            break;
        }
        let j = pr.t.iter().position(|&s| (s - t).abs() < 1e-9).unwrap();
        worst = worst.max((r.bottom_force[k] - pr.bottom_force[j]).abs() / peak);
    }
    eprintln!(
        "sweets1 box push: peak {peak} N (scene {}), worst {worst:.2e}, loss {:?}, kappa {:?}, wall {} s",
        r.bottom_force.iter().copied().fold(0.0, f64::max),
        r.loss,
        r.kappa_switch,
        r.wall_time
    );
    assert!(worst < 0.01);
}

#[test]
fn unloading_rule_switches_at_retraction_and_green_strain_runs() {
    use rheograsp::scene::KappaRule;
    let mut s = ball_setup(Vector3::zeros());
    s.settings.kappa_rule = KappaRule::Unloading;
    let r = run_scene3d(&s, |_| {}).unwrap();
    let ks = r.kappa_switch.unwrap();
    // retraction starts at 4 s: every contact point then moves away (v·n < 0)
    assert!((4.0 - 1e-9..=4.05 + 1e-9).contains(&ks), "switch {ks}");
    assert_eq!(r.kappa_switches, 1);
    // no switching: kappa stays Loading
    let mut s2 = ball_setup(Vector3::zeros());
    s2.settings.switching = false;
    let r2 = run_scene3d(&s2, |_| {}).unwrap();
    assert_eq!(r2.kappa_switches, 0);
    assert_eq!(r2.final_state.kappa, rheograsp::material::Kappa::Loading);
    // Green strain: same onset step, contact exact, released while retracting
    let mut g = ball_setup(Vector3::zeros());
    let mesh = g.model.mesh.clone();
    let p = g.model.materials[0];
    let opts = ModelOptions {
        strain: rheograsp::fem::StrainMeasure::Green,
        ..ModelOptions::default()
    };
    g.model = FeModel::new(mesh, vec![p], vec![1200.0], opts).unwrap();
    let rg = run_scene3d(&g, |_| {}).unwrap();
    let rc = run_scene3d(&ball_setup(Vector3::zeros()), |_| {}).unwrap();
    assert_eq!(rg.onset[0], rc.onset[0]);
    assert!(rg.max_penetration < 1e-6);
    let l = rg.loss[0].unwrap();
    assert!(l > 4.0 && l <= 5.0 + 1e-9);
    // quasi-static balance holds for the nonlinear step too
    let peak = rg
        .instrument_forces
        .iter()
        .map(|f| -f[0][2])
        .fold(0.0, f64::max);
    assert!(peak > 0.0);
    for (k, f) in rg.instrument_forces.iter().enumerate() {
        assert!(
            (f[0][2] + rg.bottom_force[k]).abs() <= 2e-3 * peak,
            "t={}",
            rg.t[k]
        );
    }
    eprintln!("ball, Green strain: peak {peak} N, loss {l} s");
}

/// Issue 11 item 7, consistency of curved contact: the ball scene is
/// stepped once with its instrument; every step's touching nodes and their
/// displacements at the step end are recorded. A second world of the same
/// object has no instrument: each step, exactly those nodes are prescribed
/// to the recorded displacements (constant targets, exact at the step end)
/// and κ is set where the first run switched it. The forces that hold the
/// prescribed nodes must equal the ball's contact force (1e-6 of the
/// peak) at every step, and the two final states must agree: the contact
/// engine's rows, multipliers and wrench sums are then those of a plain
/// constrained solve, for a curved instrument whose contact set grows and
/// shrinks node by node. The ball world (Cauchy strain) takes the
/// superposition fast path, the plain world a direct constrained solve, so
/// this also checks the superposed multipliers against the KKT ones.
/// Catches (tried once) the forces of the nodes that touched in this very
/// step left out of the wrench sum: worst difference 9.0e-3 of the peak.
#[test]
fn ball_contact_forces_equal_prescribing_the_touched_nodes() {
    use rheograsp::fem::Trajectory;
    use rheograsp::scenario::scene::{scene_clock, scene_world};

    let setup = ball_setup(Vector3::zeros());
    let p = setup.params();
    let mut world = scene_world(&setup.model, &setup.instruments, &[], &p);
    let mut clock = scene_clock(&setup.model, &setup.instruments, &p);
    // per step: h, t_end, touched (node, u), ball force, κ switched
    struct Rec {
        h: f64,
        t_end: Option<f64>,
        touched: Vec<(usize, [f64; 3])>,
        force: Vector3<f64>,
        switched: bool,
    }
    let mut recs = Vec::new();
    step_to_end(&mut world, &mut clock, |world, plan, out| {
        let u = &world.state().u;
        let touched = world
            .contacts()
            .iter()
            .map(|c| {
                (
                    c.node,
                    [u[3 * c.node], u[3 * c.node + 1], u[3 * c.node + 2]],
                )
            })
            .collect();
        recs.push(Rec {
            h: plan.h,
            t_end: plan.lands_on,
            touched,
            force: out.wrenches[0].force,
            switched: out.kappa_switched,
        });
    });
    let u_ball = world.state().u.clone();
    let peak = recs.iter().map(|r| r.force.norm()).fold(0.0, f64::max);
    assert!(peak > 0.0);
    assert!(
        recs.iter().any(|r| r.touched.len() > 4),
        "contact set never grew"
    );

    let mut plain = scene_world(&setup.model, &[], &[], &p);
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for r in &recs {
        plain.remove_group("held");
        for &(node, u) in &r.touched {
            for (k, &uk) in u.iter().enumerate() {
                plain.prescribe(3 * node + k, Trajectory::constant(uk), "held");
            }
        }
        let out = plain
            .step(
                r.h,
                &rheograsp::world::StepInputs {
                    poses: vec![],
                    t_end: r.t_end,
                },
            )
            .unwrap();
        let held = match plain.group("held") {
            Some(g) if !r.touched.is_empty() => {
                let f = &out.group_forces[g];
                Vector3::new(f[0], f[1], f[2])
            }
            _ => Vector3::zeros(),
        };
        worst = worst.max((held - r.force).norm() / peak);
        if r.force.norm() > 0.1 * peak {
            compared += 1;
        }
        if r.switched {
            plain.set_kappa(rheograsp::material::Kappa::Unloading);
        }
    }
    let u_plain = &plain.state().u;
    let scale = u_ball.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let du = u_ball
        .iter()
        .zip(u_plain)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    eprintln!(
        "ball vs prescribed nodes: {} steps, {compared} with > 10 % of the peak {peak} N, worst force difference {worst:.2e} of the peak, final displacement {:.2e} of max",
        recs.len(),
        du / scale
    );
    assert!(compared > 10);
    assert!(worst < 1e-6, "worst {worst:e}");
    assert!(du < 1e-6 * scale, "final displacement differs by {du:e} m");
}

/// The ball's contact loss time, predicted without the contact engine's
/// release logic (issue 11 item 2). A plain world (no instrument) replays
/// the run up to the start of the retraction (t = 4 s) with the touched
/// nodes prescribed at their recorded displacements (the consistency test
/// above shows this reproduces the state). From there each node touched at
/// 4 s is prescribed in a group of its own to move rigidly with the ball
/// (u(t) = u(4) + p(t) − p(4), the ball only translates), and the test
/// itself releases a node once its reaction pulls the node towards the ball
/// (the force on the object along the ball's radial direction at the node
/// turns negative: the ball would have to pull), one step late. The last release is the predicted loss; the engine's loss (and κ
/// switch, all-lost rule) must be within one step h = 50 ms of it, and
/// well before the ball leaves the undeformed surface (4.75 s). Catches
/// (tried once): the engine's release test with its sign flipped (no
/// release: loss never reported), and the κ switch delayed by one step.
#[test]
fn ball_loss_time_matches_a_release_predicted_from_prescribed_nodes() {
    use rheograsp::fem::Trajectory;
    use rheograsp::scenario::scene::{scene_clock, scene_world};

    let setup = ball_setup(Vector3::zeros());
    let p = setup.params();
    let t_retract = 4.0;
    let mut world = scene_world(&setup.model, &setup.instruments, &[], &p);
    let mut clock = scene_clock(&setup.model, &setup.instruments, &p);
    let mut plan_log = Vec::new();
    let mut loss_engine = None;
    let mut switch_engine = None;
    step_to_end(&mut world, &mut clock, |world, plan, out| {
        let u = &world.state().u;
        let touched: Vec<(usize, [f64; 3])> = world
            .contacts()
            .iter()
            .map(|c| {
                (
                    c.node,
                    [u[3 * c.node], u[3 * c.node + 1], u[3 * c.node + 2]],
                )
            })
            .collect();
        if out.kappa_switched {
            switch_engine = Some(out.t);
        }
        if touched.is_empty() && loss_engine.is_none() && out.t > t_retract {
            loss_engine = Some(out.t);
        }
        plan_log.push((plan.h, plan.lands_on, out.t, touched));
    });
    let loss_engine = loss_engine.expect("the engine never lost the ball");
    let ball = &setup.instruments[0];
    let p4 = ball.pose(t_retract).p;

    let mut plain = scene_world(&setup.model, &[], &[], &p);
    // (node, u at 4 s) still held after the retraction started
    let mut held: Vec<(usize, Vector3<f64>)> = Vec::new();
    let mut loss_pred = None;
    let mut h_max: f64 = 0.0;
    for (h, lands_on, t, touched) in &plan_log {
        let before = *t <= t_retract + 1e-9;
        if before {
            plain.remove_group("held");
            for &(node, u) in touched {
                for (k, &uk) in u.iter().enumerate() {
                    plain.prescribe(3 * node + k, Trajectory::constant(uk), "held");
                }
            }
        } else {
            h_max = h_max.max(*h);
            let d = ball.pose(*t).p - p4;
            for (node, u4) in &held {
                let name = format!("n{node}");
                plain.remove_group(&name);
                for k in 0..3 {
                    plain.prescribe(3 * node + k, Trajectory::constant(u4[k] + d[k]), &name);
                }
            }
        }
        let out = plain
            .step(
                *h,
                &rheograsp::world::StepInputs {
                    poses: vec![],
                    t_end: *lands_on,
                },
            )
            .unwrap();
        if before && (*t - t_retract).abs() < 1e-9 {
            // the retraction starts: hand the held set over to per-node groups
            // (the sign convention: pressed, the force on the object is down)
            let g = plain.group("held").unwrap();
            assert!(out.group_forces[g][2] < 0.0);
            plain.remove_group("held");
            held = touched
                .iter()
                .map(|&(n, u)| (n, Vector3::new(u[0], u[1], u[2])))
                .collect();
            assert!(held.len() > 4, "contact set at 4 s: {}", held.len());
        } else if !before && !held.is_empty() {
            let c = ball.pose(*t).p;
            let u = plain.state().u.clone();
            let mut kept = Vec::new();
            for &(node, u4) in &held {
                let g = plain.group(&format!("n{node}")).unwrap();
                let f = &out.group_forces[g];
                let x = setup.model.mesh.nodes[node]
                    + Vector3::new(u[3 * node], u[3 * node + 1], u[3 * node + 2]);
                let radial = (x - c).normalize();
                // f is the force on the object (the wrench convention):
                // pressed, it points away from the ball's centre
                if Vector3::new(f[0], f[1], f[2]).dot(&radial) < 0.0 {
                    plain.remove_group(&format!("n{node}"));
                } else {
                    kept.push((node, u4));
                }
            }
            held = kept;
            if held.is_empty() {
                loss_pred = Some(*t);
                plain.set_kappa(rheograsp::material::Kappa::Unloading);
            }
        }
    }
    let loss_pred = loss_pred.expect("the prescribed nodes were never all released");
    eprintln!(
        "ball loss: engine {loss_engine} s, predicted {loss_pred} s (one-step-late release), step {h_max} s, κ switch {switch_engine:?}"
    );
    assert!(
        (loss_engine - loss_pred).abs() < 0.5 * h_max,
        "engine {loss_engine} vs predicted {loss_pred}"
    );
    assert!(
        loss_engine > t_retract && loss_engine < 4.75,
        "{loss_engine}"
    );
    assert_eq!(switch_engine, Some(loss_engine));
}

/// Energy balance of both shipped 3D contact scenes (issue 11 item 6: the
/// ball is a curved instrument, the box a flat one): stepped through their
/// `World` at h = 20 ms, the work the instrument does on the object
/// (trapezoid of F·Δp with the wrench and pose of each step end; the
/// shipped instruments do not rotate, which the test checks) plus the work
/// of gravity equals the energy in the Maxwell springs + what the dashpots
/// dissipated + the kinetic energy, within 1 % over the run and per phase
/// (between the waypoint times). The terms are computed here from the
/// displacement history alone (`energy_3d`: reference tetrahedra, Cauchy
/// strain, the normalized isotropic D̂ of γ, the exact Maxwell branch
/// solution for a strain linear over the step); the branch stresses it
/// reconstructs must equal the solver's at the end (1e-8). The trapezoid
/// is second order: the ball's retraction-phase imbalance must shrink with
/// order 1.5–2.5 from h = 50 ms (1.6 %) to 20 ms (0.26 %).
///
/// This test found a clock bug: after 21,000 steps the time had drifted
/// 6e-10 s from the retraction event, the step ended just short of it and
/// the next was ~1e-10 s long, upsetting 9 contacts (box imbalance 1.35 %
/// at 10 ms); the clock now snaps within 1e-6 h. Catches (tried once) the
/// dashpot c3 dropped from the dissipation (ball imbalance 0.2 % → 1.6 %),
/// and κ ignored (loading viscosities kept after the switch: ball branch
/// reconstruction off by 57 %, imbalance 3.6 %).
#[test]
fn shipped_3d_scenes_balance_energy() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenes3d");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 2);
    for file in files {
        let name = file.file_name().unwrap().to_string_lossy().into_owned();
        let en = run_energy_3d(&file, 0.02);
        let last = en.work.len() - 1;
        let series = en.series();
        let bal = |k: usize| series.balance(k);
        let scale = en.work[last].abs().max(en.dissipated[last]);
        println!(
            "{name}: {last} steps, W {:.4e} J, W_g {:.2e} J, spring {:.4e} J, dissipated {:.4e} J, kinetic {:.1e} J, imbalance {:.2e}, branch reconstruction {:.1e}",
            en.work[last],
            en.work_gravity[last],
            en.spring[last],
            en.dissipated[last],
            en.kinetic[last],
            bal(last) / scale,
            en.branch_err
        );
        assert!(
            en.branch_err <= 1e-8,
            "{name}: branch reconstruction off by {:e}",
            en.branch_err
        );
        assert!(scale > 0.0);
        assert!(
            bal(last).abs() <= 0.01 * scale,
            "{name}: imbalance {:.3e} of {scale:.3e} J",
            bal(last)
        );
        for ph in series.phases(&en.cuts, 0) {
            let (t0, t1, imb, phase_scale) = (ph.t0, ph.t1, ph.imbalance, ph.scale);
            println!(
                "  phase {t0:.2}–{t1:.2} s: imbalance {:.2e} of {phase_scale:.3e} J",
                imb / phase_scale.max(1e-300)
            );
            assert!(
                imb.abs() <= 0.01 * phase_scale.max(1e-3 * scale),
                "{name}, phase {t0}–{t1} s: imbalance {imb:.3e} of {phase_scale:.3e} J"
            );
        }
        if name.starts_with("ball") {
            // second order of the work quadrature: the retraction phase
            let coarse = run_energy_3d(&file, 0.05);
            let worst = |e: &Energy3d| {
                e.series()
                    .phases(&e.cuts, 0)
                    .iter()
                    .map(|p| (p.imbalance / p.scale).abs())
                    .fold(0.0, f64::max)
            };
            let (a, b) = (worst(&coarse), worst(&en));
            let order = (a / b).ln() / (0.05f64 / 0.02).ln();
            println!("  worst phase imbalance {a:.2e} (50 ms) → {b:.2e} (20 ms): order {order:.2}");
            assert!((1.5..=2.5).contains(&order), "order {order}");
        }
    }
}

/// Runs a shipped 3D scene through its World at a fixed step `h` and
/// returns its energy terms (and the branch reconstruction error).
fn run_energy_3d(file: &std::path::Path, h: f64) -> Energy3d {
    use rheograsp::scenario::scene::{scene_clock, scene_world};
    let mut setup = load_scene3d(file).unwrap();
    setup.settings.dt = Some(h);
    setup.settings.dt_min = h;
    for inst in &setup.instruments {
        assert!(
            inst.path.waypoints.iter().all(|w| w.r == [0.0; 3]),
            "{}: a rotating instrument needs the M·Δθ work term",
            file.display()
        );
    }
    let p = setup.params();
    let mut world = scene_world(&setup.model, &setup.instruments, &[], &p);
    let mut clock = scene_clock(&setup.model, &setup.instruments, &p);
    let ni = setup.instruments.len();
    let mut hist = History3 {
        t: vec![0.0],
        u: vec![world.state().u.clone()],
        unloading: Vec::new(),
        force: vec![vec![Vector3::zeros(); ni]],
        p: vec![(0..ni).map(|i| world.pose(i, 0.0).p_WI).collect()],
    };
    // κ of each step = κ at its start (the end state of the step before)
    let mut unloading = false;
    step_to_end(&mut world, &mut clock, |world, _, out| {
        hist.unloading.push(unloading);
        unloading = world.state().kappa == rheograsp::material::Kappa::Unloading;
        let t = world.time();
        hist.t.push(t);
        hist.u.push(world.state().u.clone());
        hist.force
            .push(out.wrenches.iter().map(|w| w.force).collect());
        hist.p
            .push((0..ni).map(|i| world.pose(i, t).p_WI).collect());
    });
    let mut en = energy_3d(&setup.model, &hist);
    let berr = en
        .branch_end
        .iter()
        .zip(&world.state().branch)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    en.branch_err = berr / en.branch_max;
    let mut cuts: Vec<f64> = setup
        .instruments
        .iter()
        .flat_map(|i| i.path.waypoints.iter().map(|w| w.t))
        .filter(|&t| t > 0.0 && t < setup.settings.duration)
        .collect();
    cuts.push(setup.settings.duration);
    cuts.sort_by(|a, b| a.partial_cmp(b).unwrap());
    cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    en.cuts = cuts;
    en
}

/// What a 3D world run leaves for the energy balance: per step end.
struct History3 {
    t: Vec<f64>,
    u: Vec<Vec<f64>>,
    /// κ = −1 during step k (from its start state).
    unloading: Vec<bool>,
    /// Force of each instrument on the object (N).
    force: Vec<Vec<Vector3<f64>>>,
    /// Reference point of each instrument (m).
    p: Vec<Vec<Vector3<f64>>>,
}

/// Energy terms over a history (see `shipped_3d_scenes_balance_energy`).
struct Energy3d {
    t: Vec<f64>,
    work: Vec<f64>,
    work_gravity: Vec<f64>,
    spring: Vec<f64>,
    dissipated: Vec<f64>,
    kinetic: Vec<f64>,
    /// Reconstructed branch stresses at the end, ((e*2+i)*6+k).
    branch_end: Vec<f64>,
    branch_max: f64,
    /// Largest |reconstructed − solver| branch stress, relative to the largest.
    branch_err: f64,
    /// Phase boundaries (waypoint times and the end).
    cuts: Vec<f64>,
}

impl Energy3d {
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

/// Per tetrahedron (reference geometry, Cauchy strain, Voigt
/// (xx, yy, zz, yz, zx, xy) with engineering shear, Eq. 3.29): ε = B u with
/// B from the shape-function gradients; D̂ = λ̂ 1 1ᵀ + μ̂ diag(2,2,2,1,1,1),
/// λ̂ = γ/((1+γ)(1−2γ)), μ̂ = 1/(2(1+γ)). Over a step of length h the
/// strain rate is constant, so each Maxwell branch σ̇ + σ/τ = E D̂ ε̇ has
/// σ(s) = e^{−s/τ} σ_n + E τ (1 − e^{−s/τ}) D̂ ε̇; the spring stores
/// ½ σᵀ(E D̂)⁻¹σ, the dashpot dissipates ∫ σᵀ(c D̂)⁻¹σ ds (Simpson, 8
/// intervals), the dashpot c3 dissipates c3 ε̇ᵀD̂ε̇ h; c = c_i ± α_i by κ.
/// Kinetic energy with lumped masses (ρV/4 per node), v = Δu/h.
fn energy_3d(model: &FeModel<3>, hist: &History3) -> Energy3d {
    use nalgebra::{Matrix6, Vector6};
    let mesh = &model.mesh;
    let n = mesh.n_nodes();
    struct El {
        ids: [usize; 4],
        grad: [Vector3<f64>; 4],
        vol: f64,
        d: Matrix6<f64>,
        dinv: Matrix6<f64>,
        m: rheograsp::material::FiveElement,
    }
    let els: Vec<El> = mesh
        .element_iter()
        .enumerate()
        .map(|(e, ids)| {
            let x = [0, 1, 2, 3].map(|a| mesh.nodes[ids[a]]);
            let j = Matrix3::from_columns(&[x[1] - x[0], x[2] - x[0], x[3] - x[0]]);
            let vol = j.determinant() / 6.0;
            assert!(vol > 0.0, "element {e} inverted");
            let jinv = j.try_inverse().unwrap();
            // ∇N_a = J⁻ᵀ ∇ξ N_a
            let g1 = jinv.row(0).transpose();
            let g2 = jinv.row(1).transpose();
            let g3 = jinv.row(2).transpose();
            let g0 = -(g1 + g2 + g3);
            let m = model.materials[mesh.regions[e]];
            let g = m.gamma;
            let lam = g / ((1.0 + g) * (1.0 - 2.0 * g));
            let mu = 1.0 / (2.0 * (1.0 + g));
            let mut d = Matrix6::zeros();
            for a in 0..3 {
                for b in 0..3 {
                    d[(a, b)] = lam;
                }
                d[(a, a)] += 2.0 * mu;
                d[(a + 3, a + 3)] = mu;
            }
            El {
                ids: [ids[0], ids[1], ids[2], ids[3]],
                grad: [g0, g1, g2, g3],
                vol,
                d,
                dinv: d.try_inverse().unwrap(),
                m,
            }
        })
        .collect();
    let mut mass = vec![0.0; n];
    for (e, el) in els.iter().enumerate() {
        let rho = model.densities[mesh.regions[e]];
        for &a in &el.ids {
            mass[a] += rho * el.vol / 4.0;
        }
    }
    let strain = |el: &El, du: &dyn Fn(usize, usize) -> f64| -> Vector6<f64> {
        let mut h = Matrix3::zeros(); // ∂u_i/∂x_j
        for (a, &node) in el.ids.iter().enumerate() {
            for i in 0..3 {
                for jj in 0..3 {
                    h[(i, jj)] += du(node, i) * el.grad[a][jj];
                }
            }
        }
        Vector6::new(
            h[(0, 0)],
            h[(1, 1)],
            h[(2, 2)],
            h[(1, 2)] + h[(2, 1)],
            h[(2, 0)] + h[(0, 2)],
            h[(0, 1)] + h[(1, 0)],
        )
    };
    let g = model.options.gravity;
    let mut sig = vec![[Vector6::<f64>::zeros(); 2]; els.len()];
    let mut out = Energy3d {
        t: hist.t.clone(),
        work: vec![0.0],
        work_gravity: vec![0.0],
        spring: vec![0.0],
        dissipated: vec![0.0],
        kinetic: vec![0.0],
        branch_end: Vec::new(),
        branch_max: 0.0,
        branch_err: f64::NAN,
        cuts: Vec::new(),
    };
    for step in 1..hist.t.len() {
        let h = hist.t[step] - hist.t[step - 1];
        let (u0, u1) = (&hist.u[step - 1], &hist.u[step]);
        let unloading = hist.unloading[step - 1];
        let mut dis = 0.0;
        let mut spring = 0.0;
        for (e, el) in els.iter().enumerate() {
            let rate = strain(el, &|a, k| (u1[3 * a + k] - u0[3 * a + k]) / h);
            let drate = el.d * rate;
            let es = [el.m.E1, el.m.E2];
            let cs = if unloading {
                [el.m.c1 - el.m.alpha1, el.m.c2 - el.m.alpha2]
            } else {
                [el.m.c1 + el.m.alpha1, el.m.c2 + el.m.alpha2]
            };
            for i in 0..2 {
                let tau = cs[i] / es[i];
                let s0 = sig[e][i];
                let at = |s: f64| {
                    let x = (-s / tau).exp();
                    s0 * x + drate * (es[i] * tau * (1.0 - x))
                };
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
                    acc += w * s.dot(&(el.dinv * s)) / cs[i];
                }
                dis += acc * h / (3.0 * m as f64) * el.vol;
                sig[e][i] = at(h);
                out.branch_max = sig[e][i]
                    .iter()
                    .fold(out.branch_max, |mx, x| mx.max(x.abs()));
                spring += 0.5 * sig[e][i].dot(&(el.dinv * sig[e][i])) / es[i] * el.vol;
            }
            dis += el.m.c3 * rate.dot(&drate) * h * el.vol;
        }
        let mut kin = 0.0;
        let mut wg = 0.0;
        for a in 0..n {
            let v = Vector3::new(
                u1[3 * a] - u0[3 * a],
                u1[3 * a + 1] - u0[3 * a + 1],
                u1[3 * a + 2] - u0[3 * a + 2],
            ) / h;
            kin += 0.5 * mass[a] * v.norm_squared();
            wg += -mass[a] * g * (u1[3 * a + 2] - u0[3 * a + 2]);
        }
        let mut w = 0.0;
        for i in 0..hist.force[step].len() {
            let f = 0.5 * (hist.force[step - 1][i] + hist.force[step][i]);
            w += f.dot(&(hist.p[step][i] - hist.p[step - 1][i]));
        }
        out.work.push(out.work[step - 1] + w);
        out.work_gravity.push(out.work_gravity[step - 1] + wg);
        out.dissipated.push(out.dissipated[step - 1] + dis);
        out.spring.push(spring);
        out.kinetic.push(kin);
    }
    out.branch_end = sig
        .iter()
        .flat_map(|s| [s[0], s[1]])
        .flat_map(|v| v.iter().copied().collect::<Vec<_>>())
        .collect();
    out
}

/// Steps a scene world to the end of its clock on the scripted paths,
/// calling `f(world, plan, output)` after every step.
fn step_to_end(
    world: &mut rheograsp::world::World<3>,
    clock: &mut rheograsp::world::Clock,
    mut f: impl FnMut(
        &rheograsp::world::World<3>,
        &rheograsp::world::PlannedStep,
        &rheograsp::world::StepOutput<3>,
    ),
) {
    while !clock.done(world.time()) {
        let plan = clock.plan(world.time());
        let out = world
            .step(
                plan.h,
                &rheograsp::world::StepInputs {
                    poses: vec![],
                    t_end: plan.lands_on,
                },
            )
            .unwrap();
        clock.advance(&plan);
        f(world, &plan, &out);
    }
}
