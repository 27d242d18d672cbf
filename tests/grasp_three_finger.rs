//! The shipped three-finger trial (config/grasp/three-finger-semicircle.toml,
//! thesis Fig. 4.3): the three-finger hand closing on a 60 mm semicircle of
//! two materials, 2D, kinematic.
//!
//! Independent checks, everything expected computed here:
//! * **geometry by hand**: the fingertip paths from the recorded joint
//!   values by the planar two-link formulas of the URDF's dimensions (side
//!   bases at x = ±60 mm, phalanges 45 + 35 mm, middle 30 + 25 mm, 8 mm
//!   tips); they must equal the link poses the simulation reports, and they
//!   give the contact onsets (first step at which a fingertip circle reaches
//!   the undeformed dome);
//! * **Newton**: during the hold, finger forces + table support + weight =
//!   0 (to 1e-5 of the largest finger force) and the moments about the
//!   world origin balance (the weight acting at the area centroid of the
//!   deformed mesh; to 0.5 % of F·R: the small-strain model balances
//!   moments in the reference configuration);
//! * **a plain World** whose finger instruments follow the recorded link
//!   paths (mapped into the plane here) leaves the same dent under each
//!   finger and touches the same nodes;
//! * **the two materials**, by the thesis's 1D five-element model (Eq.
//!   3.58 with the preset parameters, integrated here exactly for a
//!   piecewise-linear strain): during the hold every finger stands still,
//!   so its force relaxes. For one linear viscoelastic material with one
//!   Poisson ratio (the thesis's model: every branch's Lamé pair is its
//!   modulus times the same (λ, μ) shape, Eq. 3.26) and fixed boundary
//!   displacements, the stress is the elastic solution times the 1D
//!   relaxation: F(t_2)/F(t_1) equals σ(t_2)/σ(t_1) of the 1D model driven
//!   by the same strain history (the finger's nominal indentation, from the
//!   hand-computed geometry; its scale cancels). The side fingers press the
//!   body (sweets-3-free, relaxing by a quarter within the hold), the middle
//!   finger the soft cap (sweets-1-sumc, nearly no relaxation); each finger's
//!   relaxation must match its own material's 1D figure, not the other's
//!   (the cap's sits on the body, so the middle finger's match is looser).

use nalgebra::{SVector, Vector2, Vector3};
use rheograsp::grasp::script::{resolve_trial, run_grasp, GraspObserver, GraspRun, GraspTrial};
use rheograsp::grasp::surface::{boundary_facets, dents, node_normals};
use rheograsp::grasp::{GraspError, GraspSim, GraspTrialConfig};
use rheograsp::material::presets::MaterialPresets;
use rheograsp::material::FiveElement;
use std::path::Path;

const R: f64 = 0.03; // dome radius (m)
const TIP: f64 = 0.008; // fingertip sphere radius (m)
const SIDE_X: f64 = 0.06;
const SIDE_L: [f64; 2] = [0.045, 0.035];
const MID_L: [f64; 2] = [0.03, 0.025];

fn trial() -> GraspTrial {
    trial_of(None)
}

/// The shipped trial, one sample per step; `uniform`: the whole dome of
/// that material.
fn trial_of(uniform: Option<&str>) -> GraspTrial {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("config/grasp/three-finger-semicircle.toml");
    let mut v: toml::Value = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    if let Some(m) = uniform {
        for key in ["material", "material_top"] {
            v["scene"]["object"][key] = toml::Value::String(m.into());
        }
    }
    // one sample per physics step
    let dt = v["scene"]["dt"].as_float().unwrap();
    v["output"]["sample_interval"] = toml::Value::Float(dt);
    let cfg: GraspTrialConfig = v.try_into().unwrap();
    resolve_trial(cfg, &path.display().to_string(), path.parent().unwrap()).unwrap()
}

/// Force on a link (N), torque about its origin (N m), its origin (m); world.
type LinkWrench = (Vector3<f64>, Vector3<f64>, Vector3<f64>);

/// What the observer keeps of every step.
#[derive(Default)]
struct Record {
    /// Per step: link name → (origin in the plane (x, z), angle about the
    /// plane normal of the link's x axis, measured from world x towards z).
    poses: Vec<Vec<(String, Vector2<f64>, f64)>>,
    /// Per step: (node, contact link index) of finger contacts.
    contacts: Vec<Vec<(usize, usize)>>,
    /// Per step: finger wrench (force, torque about the link origin) and
    /// link origin, world frame, per contact link; table force and moment
    /// about the world origin; the object's area centroid (world).
    wrenches: Vec<Vec<LinkWrench>>,
    support: Vec<(Vector3<f64>, Vector3<f64>)>,
    centroid: Vec<Vector3<f64>>,
    t: Vec<f64>,
    /// Final positions in the plane.
    final_positions: Vec<SVector<f64, 2>>,
}

impl GraspObserver for Record {
    fn sample(&mut self, sim: &GraspSim) -> Result<(), GraspError> {
        let poses = sim.link_poses();
        self.poses.push(
            poses
                .iter()
                .map(|(n, x)| {
                    let p = x.translation.vector;
                    let ax = x.rotation * Vector3::x();
                    (n.clone(), Vector2::new(p.x, p.z), ax.z.atan2(ax.x))
                })
                .collect(),
        );
        self.contacts.push(sim.finger_contacts());
        let origin = |l: &str| {
            poses
                .iter()
                .find(|(n, _)| n == l)
                .unwrap()
                .1
                .translation
                .vector
        };
        self.wrenches.push(
            sim.link_wrenches()
                .iter()
                .zip(sim.contact_links())
                .map(|((f, m, _), l)| (*f, *m, origin(l)))
                .collect(),
        );
        self.support.push(sim.support_wrench());
        let w = sim.world_2d().unwrap();
        let mesh = &w.model().mesh;
        let x = w.positions();
        let (mut a_sum, mut c_sum) = (0.0, Vector2::zeros());
        for e in mesh.element_iter() {
            let (p0, p1, p2) = (x[e[0]], x[e[1]], x[e[2]]);
            let a = 0.5 * ((p1 - p0).x * (p2 - p0).y - (p1 - p0).y * (p2 - p0).x);
            a_sum += a;
            c_sum += a * (p0 + p1 + p2) / 3.0;
        }
        let c = c_sum / a_sum;
        self.centroid.push(Vector3::new(c.x, 0.0, c.y));
        self.t.push(sim.time());
        self.final_positions = x;
        Ok(())
    }
}

fn run() -> (GraspTrial, GraspRun, Record) {
    run_of(trial())
}

fn run_of(trial: GraspTrial) -> (GraspTrial, GraspRun, Record) {
    let mut rec = Record::default();
    let run = run_grasp(&trial, &mut rec, |_| {}).unwrap();
    (trial, run, rec)
}

/// Fingertip circle centres in the plane (x, z) by hand from the joint
/// values and the base height: side fingers curl inwards (left about −y,
/// right about +y), the middle finger swings about +y.
fn tips(q: &dyn Fn(&str) -> f64, z_b: f64) -> [(Vector2<f64>, Vector2<f64>, f64); 3] {
    let side = |sign: f64, a: f64, b: f64| {
        // sign −1: left (base at −60 mm, curls towards +x)
        let knuckle = Vector2::new(
            sign * SIDE_X - sign * SIDE_L[0] * a.sin(),
            z_b - SIDE_L[0] * a.cos(),
        );
        let tip = knuckle
            + Vector2::new(
                -sign * SIDE_L[1] * (a + b).sin(),
                -SIDE_L[1] * (a + b).cos(),
            );
        (knuckle, tip, -sign * (a + b))
    };
    let (m1, m2) = (q("middle_proximal_joint"), q("middle_distal_joint"));
    let knuckle = Vector2::new(-MID_L[0] * m1.sin(), z_b - MID_L[0] * m1.cos());
    let mid = knuckle + Vector2::new(-MID_L[1] * (m1 + m2).sin(), -MID_L[1] * (m1 + m2).cos());
    [
        side(-1.0, q("left_proximal_joint"), q("left_distal_joint")),
        (knuckle, mid, -(m1 + m2)),
        side(1.0, q("right_proximal_joint"), q("right_distal_joint")),
    ]
}

const FINGERS: [&str; 3] = ["left_distal", "middle_distal", "right_distal"];

/// Nominal indentation (m) of each fingertip circle into the undeformed
/// dome (centre at the origin of the plane), per step.
fn indentations(run: &GraspRun) -> Vec<[f64; 3]> {
    run.samples
        .iter()
        .map(|s| {
            let q =
                |n: &str| s.joint_positions[run.joint_names.iter().position(|j| j == n).unwrap()];
            let t = tips(&q, s.base_xyz[2]);
            [0, 1, 2].map(|k| (R + TIP - t[k].1.norm()).max(0.0))
        })
        .collect()
}

#[test]
fn fingers_follow_the_hand_computed_geometry_and_touch_when_it_says() {
    let (trial, run, rec) = run();
    let dt = trial.scene.dt;
    assert_eq!(rec.poses.len(), run.samples.len());
    // the links where the hand-computed FK puts them (distal origins and
    // angles), every step
    for (s, poses) in run.samples.iter().zip(&rec.poses) {
        let q = |n: &str| s.joint_positions[run.joint_names.iter().position(|j| j == n).unwrap()];
        let t = tips(&q, s.base_xyz[2]);
        for (k, f) in FINGERS.iter().enumerate() {
            let (_, p, a) = poses.iter().find(|(n, _, _)| n == f).unwrap();
            assert!(
                (p - t[k].0).norm() < 1e-12,
                "t = {}: {f} at {p:?}, by hand {:?}",
                s.t,
                t[k].0
            );
            let da = (a - t[k].2).sin().abs();
            assert!(da < 1e-12, "t = {}: {f} angle {a} vs {}", s.t, t[k].2);
        }
    }
    // every fingertip touches: onset where the hand-computed tip circle
    // first reaches the dome (a step or two either way: the dome's
    // polygon, the fingertip's, and the object's settling under the middle
    // finger), and contact is lost after the open / retract
    let ind = indentations(&run);
    for (k, f) in FINGERS.iter().enumerate() {
        let c = run
            .contacts
            .iter()
            .find(|c| c.link == *f)
            .unwrap_or_else(|| panic!("{f} is not a contact link"));
        let onset = c.onset.unwrap_or_else(|| panic!("{f} never touched"));
        let first = run.samples[ind.iter().position(|d| d[k] > 0.0).unwrap()].t;
        assert!(
            (onset - first).abs() <= 3.0 * dt + 1e-9,
            "{f}: onset {onset} s, geometry says {first} s"
        );
        let loss = c.loss.unwrap_or_else(|| panic!("{f} never let go"));
        assert!(loss > 2.2 && loss < 2.9, "{f}: loss at {loss} s");
        assert!(c.peak_force > 0.05, "{f}: peak {} N", c.peak_force);
        // the peak indentation the script commands: 1.5 mm (middle), 2 mm (sides)
        let peak = ind.iter().map(|d| d[k]).fold(0.0, f64::max);
        let want = if k == 1 { 1.5e-3 } else { 1.95e-3 };
        assert!(
            (peak - want).abs() < 1e-4,
            "{f}: nominal indentation {peak} m"
        );
    }
    // the proximal phalanges and the palm stay clear
    for l in [
        "left_proximal",
        "right_proximal",
        "middle_proximal",
        "palm_link",
    ] {
        let c = run.contacts.iter().find(|c| c.link == l).unwrap();
        assert!(c.onset.is_none(), "{l} touched: {c:?}");
    }
    // the side fingers close symmetrically: mirror forces
    let (il, ir) = (
        run.contact_links
            .iter()
            .position(|l| l == "left_distal")
            .unwrap(),
        run.contact_links
            .iter()
            .position(|l| l == "right_distal")
            .unwrap(),
    );
    let s = run
        .samples
        .iter()
        .find(|s| (s.t - 1.7).abs() < 1e-9)
        .unwrap();
    let (fl, fr) = (
        Vector3::from(s.link_forces[il]),
        Vector3::from(s.link_forces[ir]),
    );
    assert!(
        (fl.x + fr.x).abs() < 0.05 * fl.norm() && (fl.z - fr.z).abs() < 0.05 * fl.norm(),
        "left {fl:?}, right {fr:?}"
    );
    assert!(
        fl.x < 0.0 && fr.x > 0.0,
        "the side fingers are pushed outwards"
    );
}

#[test]
fn quasi_static_balance_during_the_hold() {
    let (_, run, rec) = run();
    let weight = run.object_mass * 9.81;
    let mut checked = 0;
    for (k, s) in run.samples.iter().enumerate() {
        if !(s.t > 1.3 && s.t < 2.15) {
            continue;
        }
        let (fs, ms) = rec.support[k];
        let mut f = fs;
        let mut m = ms;
        let mut scale = weight;
        for (fl, tl, pl) in &rec.wrenches[k] {
            f += fl;
            m += tl + pl.cross(fl);
            scale = scale.max(fl.norm());
        }
        // What the object exerts on the table and the fingers adds up to
        // its weight, acting at the area centroid (one density): the
        // object's own balance, support + fingers + weight = 0, seen from
        // the other side.
        let g = Vector3::new(0.0, 0.0, -weight);
        f -= g;
        m -= rec.centroid[k].cross(&g);
        assert!(
            f.norm() < 1e-5 * scale,
            "t = {}: force sum {f:?} (scale {scale} N)",
            s.t
        );
        // Moments: the small-strain (Cauchy) model balances moments in the
        // reference configuration, so with the deformed lever arms used here
        // a residual of order F·u remains (u ~ 2 mm, measured 2.2e-3 F·R).
        assert!(m.norm() < 5e-3 * scale * R, "t = {}: moment sum {m:?}", s.t);
        checked += 1;
    }
    assert!(checked > 150, "{checked}");
}

/// The script raises the base only in "retract", after "open": the fingers
/// have let go by then (no two links carry force when it starts), so the
/// trial has no lift window, and no slip or hold is reported for it.
#[test]
fn retract_after_opening_is_not_a_lift() {
    let (trial, run, rec) = run();
    let retract = trial
        .script
        .iter()
        .find(|s| s.label == "retract")
        .expect("the shipped script retracts");
    let k = run
        .samples
        .iter()
        .position(|s| s.t > retract.start + 1e-9)
        .expect("a sample in the retract");
    let loaded = rec.wrenches[k]
        .iter()
        .filter(|(f, _, _)| f.norm() > 1e-9)
        .count();
    assert!(loaded < 2, "{loaded} links still loaded at the retract");
    assert_eq!(run.lift, None, "a retract counted as a lift");
    assert_eq!(run.max_slip, 0.0);
    assert!(!run.held);
}

/// The dent each finger leaves (after release and 1 s of recovery) equals
/// that of a plain World whose instruments follow the recorded link paths.
#[test]
fn residual_dent_under_each_finger_matches_a_plain_world_on_the_recorded_paths() {
    use rheograsp::contact::instrument::{InstrumentPath, Waypoint};
    use rheograsp::world::{ContactSettings, StepInputs, World};
    use std::sync::Arc;
    let (trial, run, rec) = run();
    let sim = GraspSim::new(&trial.scene).unwrap();
    let w0 = sim.world_2d().unwrap();
    let fe = w0.model().clone();
    let dt = trial.scene.dt;
    // instrument "link/collision" → link; its path: the link origin in the
    // plane (x = world x, y = world z) and the link's angle (0 at t = 0)
    let mut insts = Vec::new();
    let mut inst_link = Vec::new();
    for inst in w0.instruments() {
        let mut i = inst.clone();
        if let Some((link, _)) = inst.name.split_once('/') {
            let wps: Vec<Waypoint> = rec
                .t
                .iter()
                .zip(&rec.poses)
                .map(|(&t, poses)| {
                    let (_, p, a) = poses.iter().find(|(n, _, _)| n == link).unwrap();
                    Waypoint {
                        t,
                        x: p.x,
                        y: p.y,
                        angle: *a,
                    }
                })
                .collect();
            i.path = Arc::new(InstrumentPath::new(&i.name, wps).unwrap());
            inst_link.push(Some(link.to_string()));
        } else {
            inst_link.push(None); // the table
        }
        insts.push(i);
    }
    let mut world = World::new(fe, false, Vec::new(), insts, ContactSettings::default());
    let n_steps = (trial.duration / dt).round() as usize;
    let nn = world.model().mesh.n_nodes();
    let mut touched = vec![vec![false; nn]; 3];
    for _ in 0..n_steps {
        world.step(dt, &StepInputs::default()).unwrap();
        for c in world.contacts() {
            if let Some(l) = &inst_link[c.instrument] {
                if let Some(k) = FINGERS.iter().position(|f| f == l) {
                    touched[k][c.node] = true;
                }
            }
        }
    }
    // the coupled run's touched nodes per finger
    let mut coupled = vec![vec![false; nn]; 3];
    for step in &rec.contacts {
        for &(n, c) in step {
            if let Some(k) = FINGERS.iter().position(|f| *f == run.contact_links[c]) {
                coupled[k][n] = true;
            }
        }
    }
    let mesh = &world.model().mesh;
    let facets = boundary_facets(mesh);
    let normals = node_normals(mesh, &facets);
    let reference = mesh.nodes.clone();
    let plain = world.positions();
    let mut per_finger = Vec::new();
    for (k, f) in FINGERS.iter().enumerate() {
        let nodes: Vec<usize> = (0..nn).filter(|&i| touched[k][i]).collect();
        let nodes_c: Vec<usize> = (0..nn).filter(|&i| coupled[k][i]).collect();
        assert!(nodes.len() >= 3, "{f}: {} nodes touched", nodes.len());
        assert_eq!(nodes, nodes_c, "{f}: the same nodes touched");
        let deepest = |x: &[SVector<f64, 2>]| {
            dents(&reference, x, &normals, &nodes)
                .into_iter()
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let (d_plain, d_run) = (deepest(&plain), deepest(&rec.final_positions));
        assert!(d_plain > 5e-5, "{f}: plain-world dent {d_plain} m");
        assert!(
            (d_plain - d_run).abs() < 1e-3 * d_plain,
            "{f}: plain world {d_plain} m, grasp {d_run} m"
        );
        per_finger.push(d_run);
    }
    // the summary's residual dent is the deepest of them
    let deepest = per_finger.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!(
        (run.residual_dent - deepest).abs() < 1e-12 + 1e-9 * deepest,
        "{} vs {per_finger:?}",
        run.residual_dent
    );
}

/// 1D five-element stress (Eq. 3.58, single-modulus branches) for a strain
/// history sampled at `t` (piecewise linear between samples), integrated
/// exactly: over a step of constant rate ε̇ a Maxwell branch goes
/// σ ← σ e^{−rΔ} + c ε̇ (1 − e^{−rΔ}), r = E/c; the dashpot adds c3 ε̇.
/// Returns the total stress at every sample.
fn five_element_stress(p: &FiveElement, t: &[f64], eps: &[f64]) -> Vec<f64> {
    assert!(
        p.alpha1 == 0.0 && p.alpha2 == 0.0,
        "single-modulus presets only"
    );
    let mut s = [0.0, 0.0];
    let mut out = vec![0.0];
    for k in 1..t.len() {
        let h = t[k] - t[k - 1];
        let rate = (eps[k] - eps[k - 1]) / h;
        for (b, (e, c)) in [(p.E1, p.c1), (p.E2, p.c2)].into_iter().enumerate() {
            let decay = (-(e / c) * h).exp();
            s[b] = s[b] * decay + c * rate * (1.0 - decay);
        }
        out.push(s[0] + s[1] + p.c3 * rate);
    }
    out
}

/// Force relaxation F(t₂)/F(t₁) of each finger over its window (the middle
/// finger alone on the cap during "press", the side fingers during the
/// hold, the middle one still), from the FE run and from the 1D model of
/// each material driven by that finger's nominal indentation.
struct Relaxation {
    fe: [f64; 3],
    body_1d: [f64; 3],
    cap_1d: [f64; 3],
}

fn relaxation(run: &GraspRun, body: &FiveElement, cap: &FiveElement) -> Relaxation {
    let ind = indentations(run);
    let t: Vec<f64> = run.samples.iter().map(|s| s.t).collect();
    let at = |x: f64| t.iter().position(|&y| (y - x).abs() < 1e-9).unwrap();
    let force = |f: &str, k: usize| {
        let i = run.contact_links.iter().position(|l| l == f).unwrap();
        Vector3::from(run.samples[k].link_forces[i]).norm()
    };
    let mut out = Relaxation {
        fe: [0.0; 3],
        body_1d: [0.0; 3],
        cap_1d: [0.0; 3],
    };
    for (k, f) in FINGERS.iter().enumerate() {
        let (k1, k2) = if k == 1 {
            (at(0.32), at(0.78))
        } else {
            (at(1.25), at(2.15))
        };
        assert!(
            (ind[k1][k] - ind[k2][k]).abs() < 1e-12,
            "{f} moves in its window"
        );
        if k == 1 {
            for kk in k1..=k2 {
                assert!(force("left_distal", kk) == 0.0 && force("right_distal", kk) == 0.0);
            }
        }
        let eps: Vec<f64> = ind.iter().map(|d| d[k]).collect();
        let ratio_1d = |p: &FiveElement| {
            let s = five_element_stress(p, &t, &eps);
            s[k2] / s[k1]
        };
        out.fe[k] = force(f, k2) / force(f, k1);
        out.body_1d[k] = ratio_1d(body);
        out.cap_1d[k] = ratio_1d(cap);
    }
    out
}

/// The two materials show in the fingers' force relaxation (module docs).
/// Uniform domes first: there every finger relaxes as the 1D model of the
/// material says (within a tenth of the gap between the two materials'
/// figures; measured: 0.1 % for the side fingers, 6 % for the middle one,
/// whose contact patch grows during its ramp). Then the two-material dome:
/// the side fingers relax as the body (within 15 % of the gap; measured
/// 10 %: the cap above them does not relax), the middle finger between the
/// two, nearer its cap (measured 35 % of the way towards the body: the
/// stress under a 10 mm contact reaches through the 8 mm cap), and each far
/// from what it does on a dome of the other material.
#[test]
fn each_finger_relaxes_as_its_own_material_while_it_holds() {
    let base = trial();
    let presets = MaterialPresets::shipped();
    let o = &base.config.scene.object;
    let (body_name, cap_name) = (o.material.clone(), o.material_top.clone().unwrap());
    let body = presets.get(&body_name).unwrap().params;
    let cap = presets.get(&cap_name).unwrap().params;
    let mut report = Vec::new();
    let mut uniform = Vec::new();
    for (name, is_body) in [(&body_name, true), (&cap_name, false)] {
        let (_, run, _) = run_of(trial_of(Some(name)));
        let r = relaxation(&run, &body, &cap);
        for (k, f) in FINGERS.iter().enumerate() {
            let (own, other) = if is_body {
                (r.body_1d[k], r.cap_1d[k])
            } else {
                (r.cap_1d[k], r.body_1d[k])
            };
            report.push(format!(
                "uniform {name}, {f}: FE {:.4}, 1D {own:.4} (other material {other:.4})",
                r.fe[k]
            ));
            assert!((own - other).abs() > 0.1, "{}", report.join("\n"));
            assert!(
                (r.fe[k] - own).abs() < 0.1 * (own - other).abs(),
                "{}",
                report.join("\n")
            );
        }
        uniform.push(r.fe);
    }
    let (_, run, _) = run();
    let r = relaxation(&run, &body, &cap);
    for (k, f) in FINGERS.iter().enumerate() {
        let (own, other, tol, on_other) = if k == 1 {
            (r.cap_1d[k], r.body_1d[k], 0.5, uniform[0][k])
        } else {
            (r.body_1d[k], r.cap_1d[k], 0.15, uniform[1][k])
        };
        let gap = (own - other).abs();
        report.push(format!(
            "two materials, {f}: FE {:.4}, own material 1D {own:.4}, other 1D {other:.4}",
            r.fe[k]
        ));
        assert!((r.fe[k] - own).abs() < tol * gap, "{}", report.join("\n"));
        assert!(
            (r.fe[k] - other).abs() > (r.fe[k] - own).abs(),
            "{}",
            report.join("\n")
        );
        assert!(
            (r.fe[k] - on_other).abs() > 0.5 * gap,
            "{f}: the same as on a uniform dome of the other material\n{}",
            report.join("\n")
        );
    }
    eprintln!("{}", report.join("\n"));
}
