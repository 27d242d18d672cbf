//! The Coulomb friction law alone (issue 9, "a block pressed on a tilted plate
//! slides when tan θ > μ and sticks when below").
//!
//! A rigid block of mass m rests on a plate tilted by θ and is pressed onto it
//! by an extra force P along the plate's inward normal. Each step asks the law
//! whether the contact force that would hold the block at rest,
//! f_hold = −(m g + P_vec), lies in the friction cone. If it sticks the block
//! stays; if it slips the block accelerates along the plate under gravity plus
//! the returned friction force. The closed form is the textbook one:
//! it sticks iff m g sin θ ≤ μ (m g cos θ + P), and otherwise slides
//! s(t) = ½ a t² with a = g sin θ − μ (g cos θ + P / m).
//!
//! What it catches: a friction force that does not oppose the slip (the block
//! would accelerate faster than g sin θ), a cone test on the wrong component
//! (tangential vs normal swapped: sticks at any angle for μ > cot θ), a return
//! mapping that does not land on the cone (wrong distance).

use nalgebra::{SVector, Vector2, Vector3};
use rheograsp::contact::friction::{classify, ContactLaw, ContactMode};

const G: f64 = 9.81;

/// Slide distance after `t_end` for a block on a plate with unit outward
/// normal `n` (pointing from the plate into the block), gravity `g_vec`,
/// extra press `press` (N, along −n), explicit symplectic Euler with step h.
fn slide<const D: usize>(
    law: ContactLaw,
    m: f64,
    n: SVector<f64, D>,
    g_vec: SVector<f64, D>,
    press: f64,
    t_end: f64,
    h: f64,
) -> f64 {
    let mut x = SVector::<f64, D>::zeros();
    let mut v = SVector::<f64, D>::zeros();
    let steps = (t_end / h).round() as usize;
    let load = g_vec * m - n * press; // everything but the contact force
    for _ in 0..steps {
        // the contact force that keeps the block at rest (velocity zero), or
        // that cancels the normal load while it slides
        let f_hold = -load - v * (m / h);
        let f_hold_n = n * f_hold.dot(&n);
        let f = match classify(law, &f_hold, &n, 0.0) {
            ContactMode::Stick => f_hold,
            ContactMode::Slip { force } => f_hold_n + force,
            ContactMode::Release => panic!("the plate pushes: no release expected"),
        };
        v += (load + f) * (h / m);
        x += v * h;
    }
    x.norm()
}

fn closed_form(theta: f64, mu: f64, m: f64, press: f64, t: f64) -> f64 {
    let a = G * theta.sin() - mu * (G * theta.cos() + press / m);
    if a <= 0.0 {
        0.0
    } else {
        0.5 * a * t * t
    }
}

#[test]
fn tilted_plate_2d_sticks_below_and_slides_above_tan_theta() {
    let (m, t_end, h) = (0.05, 0.5, 1e-4);
    let mu = 0.4; // atan(0.4) = 21.8°
    for deg in [5.0f64, 15.0, 21.0, 23.0, 30.0, 45.0, 60.0] {
        let th = deg.to_radians();
        // plate normal tilted by θ from vertical, gravity straight down
        let n = Vector2::new(-th.sin(), th.cos());
        let g = Vector2::new(0.0, -G);
        let s = slide(ContactLaw::Coulomb { mu }, m, n, g, 0.0, t_end, h);
        let s_ref = closed_form(th, mu, m, 0.0, t_end);
        if th.tan() < mu {
            assert!(s < 1e-12, "θ = {deg}°: tan θ < μ must stick, slid {s} m");
        } else {
            assert!(
                (s - s_ref).abs() <= 2e-3 * s_ref,
                "θ = {deg}°: slid {s} m, closed form {s_ref} m"
            );
        }
        // stick law never slides
        assert!(slide(ContactLaw::Stick, m, n, g, 0.0, t_end, h) < 1e-12);
    }
}

#[test]
fn tilted_plate_3d_with_press_force() {
    let (m, t_end, h) = (0.05, 0.5, 1e-4);
    let mu = 0.3;
    let press = 0.2; // N
                     // plate tilted by θ about an oblique horizontal axis
    let axis = Vector3::new(1.0, 2.0, 0.0).normalize();
    for deg in [10.0f64, 20.0, 25.0, 30.0, 40.0] {
        let th = deg.to_radians();
        let rot = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), th);
        let n = rot * Vector3::z();
        let g = Vector3::new(0.0, 0.0, -G);
        let s = slide(ContactLaw::Coulomb { mu }, m, n, g, press, t_end, h);
        let s_ref = closed_form(th, mu, m, press, t_end);
        // sticks iff m g sin θ ≤ μ (m g cos θ + P)
        let sticks = m * G * th.sin() <= mu * (m * G * th.cos() + press);
        if sticks {
            assert!(s < 1e-12, "θ = {deg}°: must stick, slid {s} m");
        } else {
            assert!(s_ref > 0.0);
            assert!(
                (s - s_ref).abs() <= 2e-3 * s_ref,
                "θ = {deg}°: slid {s} m, closed form {s_ref} m"
            );
        }
    }
}

#[test]
fn frictionless_plate_slides_at_g_sin_theta() {
    let th = 30f64.to_radians();
    let n = Vector2::new(-th.sin(), th.cos());
    let s = slide(
        ContactLaw::Coulomb { mu: 0.0 },
        0.1,
        n,
        Vector2::new(0.0, -G),
        0.0,
        0.2,
        1e-4,
    );
    let s_ref = 0.5 * G * th.sin() * 0.04;
    assert!((s - s_ref).abs() <= 2e-3 * s_ref, "{s} vs {s_ref}");
}

// ---------------------------------------------------------------------------
// Friction inside the contact engine (World): FE blocks on plates.
// ---------------------------------------------------------------------------

use rheograsp::contact::contacts::StickSlip;
use rheograsp::contact::instrument::{
    Instrument, InstrumentPath, InstrumentShape, ShapeSpec, Waypoint,
};
use rheograsp::contact::instrument3d::{
    Instrument3, InstrumentPath3, InstrumentShape3, ShapeSpec3, Waypoint3,
};
use rheograsp::contact::kappa::KappaControl;
use rheograsp::fem::{FeModel, ModelOptions};
use rheograsp::material::FiveElement;
use rheograsp::mesh::box3d::box_tets;
use rheograsp::mesh::structured::{rectangle, DiagonalPattern};
use rheograsp::world::{ContactSettings, Dim, DimOps, InstrumentOf, StepInputs, StepOutput, World};

/// A stiff, very slowly relaxing block material: Maxwell branches with
/// τ = c/E = 100 s (no creep over the 0.5 s runs), no parallel dashpot.
fn block_material() -> FiveElement {
    FiveElement::single(0.3, 5e4, 5e4, 5e6, 5e6, 0.0)
}

const RHO: f64 = 1000.0;

fn options() -> ModelOptions {
    ModelOptions {
        gravity: G,
        ..ModelOptions::default()
    }
}

/// 2D block W × H (origin bottom-left) of nx × ny cells.
fn block_2d(w: f64, hgt: f64, nx: usize, ny: usize) -> FeModel<2> {
    let mesh = rectangle(w, hgt, nx, ny, DiagonalPattern::Right).unwrap();
    FeModel::new(mesh, vec![block_material()], vec![RHO], options()).unwrap()
}

/// 3D block W × T × H (origin at a bottom corner).
fn block_3d(w: f64, t: f64, hgt: f64, n: [usize; 3]) -> FeModel<3> {
    let mesh = box_tets(w, t, hgt, n[0], n[1], n[2]).unwrap();
    FeModel::new(mesh, vec![block_material()], vec![RHO], options()).unwrap()
}

fn box_2d(name: &str, w: f64, hgt: f64, waypoints: Vec<(f64, f64, f64)>) -> Instrument {
    let spec = ShapeSpec {
        shape: InstrumentShape::Box,
        width: Some(w),
        height: Some(hgt),
        radius: None,
        length: None,
        points: None,
        segments: 48,
    };
    let wp = waypoints
        .into_iter()
        .map(|(t, x, y)| Waypoint {
            t,
            x,
            y,
            angle: 0.0,
        })
        .collect();
    Instrument::new(
        name,
        spec,
        InstrumentPath::new(name, wp).unwrap(),
        None,
        false,
    )
    .unwrap()
}

fn box_3d(name: &str, size: [f64; 3], p: [f64; 3]) -> Instrument3 {
    let spec = ShapeSpec3 {
        shape: InstrumentShape3::Box,
        size: Some(size),
        radius: None,
        points: None,
        segments: 24,
    };
    let wp = vec![Waypoint3 {
        t: 0.0,
        p,
        r: [0.0; 3],
    }];
    Instrument3::new(name, spec, InstrumentPath3::new(name, wp).unwrap(), None).unwrap()
}

fn settings() -> ContactSettings {
    ContactSettings {
        kappa: KappaControl::Manual,
        ..ContactSettings::default()
    }
}

/// Lumped nodal masses (kg), from the model's gravity load f = M g.
fn node_masses<const D: usize>(model: &FeModel<D>) -> Vec<f64> {
    let f = model.gravity_load();
    (0..model.mesh.n_nodes())
        .map(|n| -f[n * D + D - 1] / G)
        .collect()
}

/// Gravity tilted by θ about the plate normal: g (sin θ, 0.., −cos θ), as a
/// nodal load M g (lumped).
fn tilted_gravity<const D: usize>(model: &FeModel<D>, theta: f64) -> Vec<f64> {
    let m = node_masses(model);
    let mut f = vec![0.0; model.n_dofs()];
    for (n, mn) in m.iter().enumerate() {
        f[n * D] = mn * G * theta.sin();
        f[n * D + D - 1] = -mn * G * theta.cos();
    }
    f
}

/// Centre-of-mass velocity component k (m/s).
fn cm_velocity<const D: usize>(world: &World<D>, masses: &[f64], k: usize) -> f64
where
    Dim<D>: DimOps<D>,
{
    let v = &world.state().v;
    let mt: f64 = masses.iter().sum();
    masses
        .iter()
        .enumerate()
        .map(|(n, m)| m * v[n * D + k])
        .sum::<f64>()
        / mt
}

fn cm_displacement<const D: usize>(world: &World<D>, masses: &[f64], k: usize) -> f64
where
    Dim<D>: DimOps<D>,
{
    let u = &world.state().u;
    let mt: f64 = masses.iter().sum();
    masses
        .iter()
        .enumerate()
        .map(|(n, m)| m * u[n * D + k])
        .sum::<f64>()
        / mt
}

/// What a tilted-plate run measured.
#[derive(Debug)]
struct Tilt {
    /// Mean CM acceleration along the plate over the measuring window (m/s²).
    accel: f64,
    /// CM displacement along the plate at the end (m).
    slide: f64,
    /// Slipping contacts / contacts at the end.
    slipping: usize,
    contacts: usize,
    /// Largest |Σ|f_t| − μ Σ f_n| / (μ Σ f_n) over the window's steps in
    /// which every contact slips.
    cone_error: f64,
    /// Steps of the window in which every contact slipped.
    all_slip_steps: usize,
    /// Normal force sum / (m g cos θ) at the end.
    normal_ratio: f64,
    /// Energy terms over the window (J): gravity work, Δ kinetic, Δ stored,
    /// friction dissipation.
    energy: [f64; 4],
}

/// A free block resting on a plate (instrument 0) with gravity tilted by θ,
/// contact law `law`; stepped with h for `t_end`; the window for the
/// acceleration, the cone and the energy starts at `t_a`.
fn tilted_run<const D: usize>(
    model: FeModel<D>,
    plate: InstrumentOf<D>,
    law: ContactLaw,
    theta: f64,
    h: f64,
    t_a: f64,
    t_end: f64,
) -> Tilt
where
    Dim<D>: DimOps<D>,
{
    let masses = node_masses(&model);
    let mt: f64 = masses.iter().sum();
    let f_g = tilted_gravity(&model, theta);
    let mut world = World::new(model, false, Vec::new(), vec![plate], settings());
    world.set_contact_law(0, law).unwrap();
    world.set_external_load(f_g.clone()).unwrap();
    let n_steps = (t_end / h).round() as usize;
    let k_a = (t_a / h).round() as usize;
    let mut v_a = 0.0;
    let mut cone_error: f64 = 0.0;
    let mut all_slip_steps = 0;
    let mut last: Option<StepOutput<D>> = None;
    // energy bookkeeping over the window
    let kinetic = |w: &World<D>| -> f64 {
        let v = &w.state().v;
        masses
            .iter()
            .enumerate()
            .map(|(n, m)| 0.5 * m * (0..D).map(|k| v[n * D + k].powi(2)).sum::<f64>())
            .sum()
    };
    let stored = |w: &World<D>| -> f64 {
        // τ = 100 s ≫ the run: the Maxwell springs carry E1 + E2 D̂ ε
        let m = block_material();
        w.model().elastic_energy(&w.state().u, m.E1 + m.E2)
    };
    let (mut w_g, mut d_fric) = (0.0, 0.0);
    let (mut ke_a, mut st_a) = (0.0, 0.0);
    for k in 0..n_steps {
        if k == k_a {
            v_a = cm_velocity(&world, &masses, 0);
            ke_a = kinetic(&world);
            st_a = stored(&world);
        }
        let u0 = world.state().u.clone();
        let out = world.step(h, &StepInputs::default()).unwrap();
        assert!(out.settled, "step {k}: passes did not settle");
        if k >= k_a {
            let u1 = &world.state().u;
            w_g += f_g
                .iter()
                .zip(u1)
                .zip(&u0)
                .map(|((f, a), b)| f * (a - b))
                .sum::<f64>();
            // friction dissipation: −f_fric · Δx of each slipping node (the
            // plate is at rest)
            for c in world.contacts() {
                if c.mode == StickSlip::Slip {
                    let dx =
                        SVector::<f64, D>::from_fn(|i, _| u1[c.node * D + i] - u0[c.node * D + i]);
                    d_fric -= c.friction.dot(&dx);
                }
            }
            let wr = &out.wrenches[0];
            if wr.slipping == wr.contacts && wr.contacts > 0 {
                if let ContactLaw::Coulomb { mu } = law {
                    let e = (wr.tangential_magnitude - mu * wr.normal).abs() / (mu * wr.normal);
                    cone_error = cone_error.max(e);
                }
                all_slip_steps += 1;
            }
        }
        last = Some(out);
    }
    let t_win = (n_steps - k_a) as f64 * h;
    let v_b = cm_velocity(&world, &masses, 0);
    let out = last.unwrap();
    let wr = &out.wrenches[0];
    Tilt {
        accel: (v_b - v_a) / t_win,
        slide: cm_displacement(&world, &masses, 0),
        slipping: wr.slipping,
        contacts: wr.contacts,
        cone_error,
        all_slip_steps,
        normal_ratio: wr.normal / (mt * G * theta.cos()),
        energy: [w_g, kinetic(&world) - ke_a, stored(&world) - st_a, d_fric],
    }
}

fn floor_2d(w: f64) -> Instrument {
    // top face at y = 0, long enough for the slide
    box_2d("plate", 2.0, 0.02, vec![(0.0, w / 2.0, -0.01)])
}

fn floor_3d() -> Instrument3 {
    box_3d("plate", [2.0, 2.0, 0.02], [0.0, 0.0, -0.01])
}

/// A free 2D FE block on a plate with gravity tilted by θ (the plate's
/// frame): it sticks when tan θ < μ and slides when tan θ > μ; while it
/// slides its mean acceleration along the plate is g (sin θ − μ cos θ)
/// within 3 % (closed form of a block on an incline), and every step in
/// which all contacts slip has Σ|f_t| = μ Σ f_n to 1e-6 (the lagged friction
/// fixed point). Broken on purpose once: with the friction direction
/// flipped in the engine (force terms n + μ ŝ instead of n − μ ŝ, and the
/// lagged load's sign) the "sticking" block slides 0.37 m in 0.3 s (more
/// than free sliding, 0.16 m) and the stick check fails.
#[test]
fn world_block_on_tilted_plate_2d_sticks_below_slides_above_tan_theta() {
    let (w, hgt) = (0.02, 0.01);
    let mu = 0.5;
    let h = 1e-3;
    // tan θ = 0.4 < μ: sticks
    let th_stick = 0.4f64.atan();
    let s = tilted_run(
        block_2d(w, hgt, 8, 4),
        floor_2d(w),
        ContactLaw::Coulomb { mu },
        th_stick,
        h,
        0.05,
        0.3,
    );
    println!("2D stick: {s:?}");
    assert_sticks(&s, th_stick, 0.3);
    // tan θ = 0.7 > μ: slides at g (sin θ − μ cos θ)
    let th = 0.7f64.atan();
    let r = tilted_run(
        block_2d(w, hgt, 8, 4),
        floor_2d(w),
        ContactLaw::Coulomb { mu },
        th,
        h,
        0.05,
        0.3,
    );
    println!("2D slide: {r:?}");
    assert_slides(&r, th, mu);
    assert!(r.all_slip_steps > 200, "{r:?}");
    assert!(r.cone_error < 1e-6, "Σ|f_t| vs μ Σ f_n: {}", r.cone_error);
    assert!((r.normal_ratio - 1.0).abs() < 0.01, "{r:?}");
}

/// The same in 3D: a free tetrahedral block on a plate, gravity tilted by θ
/// along x. Broken on purpose as the 2D test (friction direction flipped in
/// the engine): the sticking block slides 0.21 m and the test fails.
#[test]
fn world_block_on_tilted_plate_3d_sticks_below_slides_above_tan_theta() {
    let mu = 0.4;
    let h = 1e-3;
    let th_stick = 0.3f64.atan();
    let s = tilted_run(
        block_3d(0.02, 0.02, 0.01, [4, 4, 2]),
        floor_3d(),
        ContactLaw::Coulomb { mu },
        th_stick,
        h,
        0.05,
        0.25,
    );
    println!("3D stick: {s:?}");
    assert_sticks(&s, th_stick, 0.25);
    let th = 0.6f64.atan();
    let r = tilted_run(
        block_3d(0.02, 0.02, 0.01, [4, 4, 2]),
        floor_3d(),
        ContactLaw::Coulomb { mu },
        th,
        h,
        0.05,
        0.25,
    );
    println!("3D slide: {r:?}");
    assert_slides(&r, th, mu);
    assert!(r.cone_error < 1e-6, "Σ|f_t| vs μ Σ f_n: {}", r.cone_error);
    assert!((r.normal_ratio - 1.0).abs() < 0.01, "{r:?}");
}

/// Energy of the sliding block (2D, tan θ = 0.7, μ = 0.5) over 0.05–0.3 s:
/// the work of gravity equals Δ kinetic + Δ stored (Maxwell springs,
/// E1 + E2 with τ = 100 s, so their dashpots dissipate nothing measurable;
/// c3 = 0) + the friction dissipation Σ −f_fric·Δx_node (= μ f_n |slip|),
/// within 1 %. Each term is computed here from the states and the contacts'
/// friction forces. Broken on purpose: with the friction direction flipped
/// in the engine the friction does positive work (−3.4 mJ "dissipated" of
/// 4.8 mJ gravity work) and the test fails.
#[test]
fn world_sliding_block_energy_balance() {
    let (w, hgt) = (0.02, 0.01);
    let th = 0.7f64.atan();
    let r = tilted_run(
        block_2d(w, hgt, 8, 4),
        floor_2d(w),
        ContactLaw::Coulomb { mu: 0.5 },
        th,
        1e-3,
        0.05,
        0.3,
    );
    let [w_g, d_ke, d_st, d_fr] = r.energy;
    let imbalance = w_g - d_ke - d_st - d_fr;
    println!(
        "W_g {w_g:.5e} J, ΔKE {d_ke:.5e} J, Δstored {d_st:.3e} J, friction {d_fr:.5e} J, imbalance {:.2e}",
        imbalance / w_g
    );
    assert!(d_fr > 0.3 * w_g, "friction must dissipate: {d_fr} of {w_g}");
    assert!(
        imbalance.abs() < 0.01 * w_g,
        "imbalance {imbalance} of {w_g} J"
    );
}

/// A free block with (vertical) gravity resting on a sticking floor
/// instrument comes to rest with the floor's force equal to its weight (the
/// grasp trials rest objects on a table this way). Broken on purpose: with
/// the friction direction flipped in the engine the Coulomb floor pushes
/// the block sideways and the tangential-force check fails.
#[test]
fn world_free_block_rests_on_stick_floor() {
    let (w, hgt) = (0.02, 0.01);
    for law in [ContactLaw::Stick, ContactLaw::Coulomb { mu: 0.3 }] {
        let model = block_2d(w, hgt, 8, 4);
        let m: f64 = node_masses(&model).iter().sum();
        let masses = node_masses(&model);
        let mut world = World::new(model, false, Vec::new(), vec![floor_2d(w)], settings());
        world.set_contact_law(0, law).unwrap();
        let mut out = None;
        for _ in 0..200 {
            out = Some(world.step(1e-3, &StepInputs::default()).unwrap());
        }
        let out = out.unwrap();
        let f = out.wrenches[0].force;
        let v = cm_velocity(&world, &masses, 1);
        println!(
            "{law:?}: support {:.6e} N, weight {:.6e} N, v_cm {v:.2e} m/s",
            f[1],
            m * G
        );
        assert!(
            (f[1] - m * G).abs() < 1e-6 * m * G,
            "{law:?}: support {} vs weight {}",
            f[1],
            m * G
        );
        assert!(f[0].abs() < 1e-9 * m * G);
        assert!(v.abs() < 1e-6, "{law:?}: still moving at {v} m/s");
        assert_eq!(out.wrenches[0].slipping, 0);
    }
    // 3D
    let model = block_3d(0.02, 0.02, 0.01, [3, 3, 2]);
    let m: f64 = node_masses(&model).iter().sum();
    let mut world = World::new(model, false, Vec::new(), vec![floor_3d()], settings());
    let mut out = None;
    for _ in 0..200 {
        out = Some(world.step(1e-3, &StepInputs::default()).unwrap());
    }
    let f = out.unwrap().wrenches[0].force;
    assert!(
        (f[2] - m * G).abs() < 1e-6 * m * G,
        "3D support {} vs weight {}",
        f[2],
        m * G
    );
}

/// The tilted-plate slide on the KKT path (corotational strain: no
/// superposition, the friction magnitude is a lagged fixed point over the
/// passes): same closed form, g (sin θ − μ cos θ) within 3 %, and Σ|f_t| =
/// μ Σ f_n to 1e-6 once the passes settle. Broken on purpose: with the
/// lagged load's sign flipped the block accelerates at 9.6 m/s² and the
/// test fails.
#[test]
fn world_tilted_plate_kkt_path_matches_closed_form() {
    let (w, hgt) = (0.02, 0.01);
    let mu = 0.5;
    let th = 0.7f64.atan();
    let mesh = rectangle(w, hgt, 8, 4, DiagonalPattern::Right).unwrap();
    let opts = ModelOptions {
        strain: rheograsp::fem::StrainMeasure::Corotational,
        ..options()
    };
    let model = FeModel::new(mesh, vec![block_material()], vec![RHO], opts).unwrap();
    let r = tilted_run(
        model,
        floor_2d(w),
        ContactLaw::Coulomb { mu },
        th,
        1e-3,
        0.05,
        0.2,
    );
    println!("KKT slide: {r:?}");
    assert_slides(&r, th, mu);
    assert!(r.cone_error < 1e-6, "Σ|f_t| vs μ Σ f_n: {}", r.cone_error);
}

/// A block that sticks (tan θ < μ): it moved less than 1e-3 of the free
/// slide ½ g sin θ t², every contact sticks, the normal force carries
/// m g cos θ (1 %).
fn assert_sticks(s: &Tilt, th: f64, t_end: f64) {
    let free = 0.5 * G * th.sin() * t_end.powi(2);
    assert!(
        s.slide.abs() < 1e-3 * free,
        "sticking block slid {} m (free slide along the plate {free} m)",
        s.slide
    );
    assert!(s.contacts > 0 && s.slipping == 0, "{s:?}");
    assert!((s.normal_ratio - 1.0).abs() < 0.01, "{s:?}");
}

/// A block that slides (tan θ > μ): its acceleration is the closed form
/// g (sin θ − μ cos θ) within 3 %, and every contact slips at the end.
fn assert_slides(r: &Tilt, th: f64, mu: f64) {
    let a = G * (th.sin() - mu * th.cos());
    assert!(
        (r.accel - a).abs() < 0.03 * a,
        "a = {} m/s², closed form {a}",
        r.accel
    );
    assert!(r.contacts > 0 && r.slipping == r.contacts, "{r:?}");
}

/// What a squeeze-and-pull run measured.
#[derive(Debug)]
struct Pull {
    /// Mean normal force of each plate over the lift (N).
    squeeze: f64,
    /// Weight m g (N).
    weight: f64,
    /// Block CM rise at the end / plate rise.
    rise_ratio: f64,
}

/// A free 2D block (W = H = 20 mm, 4 g) rests on a sticking floor; two
/// plates with friction μ squeeze it from the sides to a depth `depth`
/// each (0.02–0.1 s), hold, then lift by 5 mm along a smooth-step
/// (0.15–0.25 s, peak acceleration 3 m/s²) and hold to 0.3 s.
fn squeeze_and_pull(mu: f64, depth: f64) -> Pull {
    let (w, hgt) = (0.02, 0.02);
    let model = block_2d(w, hgt, 8, 8);
    let masses = node_masses(&model);
    let weight = masses.iter().sum::<f64>() * G;
    let lift = 0.005;
    let (t_l0, t_l1) = (0.15, 0.25);
    let plate = |name: &str, x_touch: f64, side: f64| {
        // plate 10 mm thick, 40 mm tall, its inner face at x_touch
        let xc = |inner: f64| inner - side * 0.005;
        let mut wp = vec![
            (0.0, xc(x_touch), 0.021),
            (0.02, xc(x_touch), 0.021),
            (0.1, xc(x_touch + side * depth), 0.021),
        ];
        let n = 100;
        for k in 0..=n {
            let s = k as f64 / n as f64;
            let smooth = s * s * (3.0 - 2.0 * s);
            wp.push((
                t_l0 + s * (t_l1 - t_l0),
                xc(x_touch + side * depth),
                0.021 + lift * smooth,
            ));
        }
        box_2d(name, 0.01, 0.04, wp).with_contact_law(ContactLaw::Coulomb { mu })
    };
    let instruments = vec![
        floor_2d(w),
        plate("left", 0.0, 1.0),
        plate("right", w, -1.0),
    ];
    let mut world = World::new(model, false, Vec::new(), instruments, settings());
    let h = 1e-3;
    let mut squeeze = 0.0;
    let mut n_lift = 0;
    for k in 0..300 {
        let out = world.step(h, &StepInputs::default()).unwrap();
        assert!(out.settled, "step {k} did not settle");
        let t = world.time();
        if t > t_l0 && t <= t_l1 {
            squeeze += 0.5 * (out.wrenches[1].normal + out.wrenches[2].normal);
            n_lift += 1;
        }
    }
    Pull {
        squeeze: squeeze / n_lift as f64,
        weight,
        rise_ratio: cm_displacement(&world, &masses, 1) / lift,
    }
}

/// Squeeze and pull: a free block squeezed between two plates with normal
/// force N each and lifted moves with the plates when the Coulomb estimate
/// 2 μ N exceeds the weight (plus the lift's m a, ≤ 8 % here), and stays on
/// the floor when it is below; both cases at the same squeeze, far from the
/// limit (2μN/mg ≈ 2 and ≈ 0.5). The plates' friction is set per
/// instrument (`with_contact_law`), the floor sticks. Broken on purpose:
/// with the friction direction flipped in the engine the squeeze collapses
/// (2μN/mg = 0.21) and the held case fails.
#[test]
fn world_squeeze_and_pull_holds_above_coulomb_limit_and_slips_below() {
    let depth = 3e-5;
    let probe = squeeze_and_pull(0.6, depth);
    println!(
        "μ = 0.6: {probe:?}, 2μN/mg = {:.3}",
        2.0 * 0.6 * probe.squeeze / probe.weight
    );
    let mu_hold = 0.6;
    let ratio_hold = 2.0 * mu_hold * probe.squeeze / probe.weight;
    assert!(
        ratio_hold > 1.3,
        "squeeze too weak for the held case: 2μN/mg = {ratio_hold}"
    );
    assert!(
        probe.rise_ratio > 0.95,
        "held case: block rose {} of the plates",
        probe.rise_ratio
    );
    let mu_slip = 0.15;
    let slip = squeeze_and_pull(mu_slip, depth);
    let ratio_slip = 2.0 * mu_slip * slip.squeeze / slip.weight;
    println!("μ = {mu_slip:.3}: {slip:?}, 2μN/mg = {ratio_slip:.3}");
    assert!(
        ratio_slip < 0.8,
        "slip case not below the limit: {ratio_slip}"
    );
    assert!(
        slip.rise_ratio < 0.05,
        "slip case: block rose {} of the plates",
        slip.rise_ratio
    );
}

/// The scene field `friction` (2D and 3D): a number is Coulomb μ on that
/// instrument only, `"stick"` or no field is the sticking contact, the world
/// built from the scene carries it; bad values are errors that name the
/// field. (Not run broken: it compares the parsed law with the literal in
/// the file, so a resolver that drops the field fails the first check.)
#[test]
fn scene_friction_field_sets_the_law_per_instrument() {
    use rheograsp::scene::run3d::{resolve_scene3d, Scene3dConfig};
    use rheograsp::scene::{resolve_scene, SceneConfig};
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let text2 =
        std::fs::read_to_string(root.join("config/scenes/fig4-7-circle-two-instruments.toml"))
            .unwrap();
    let with = |text: &str, name: &str, value: &str| {
        let key = format!("name = \"{name}\"");
        assert!(text.contains(&key));
        text.replacen(&key, &format!("{key}\nfriction = {value}"), 1)
    };
    let parse2 = |t: &str| -> Result<rheograsp::scene::SceneSetup, String> {
        let cfg: SceneConfig = toml::from_str(t).map_err(|e| e.to_string())?;
        resolve_scene(cfg, "f.toml", &root.join("config/scenes")).map_err(|e| e.to_string())
    };
    let s = parse2(&with(&text2, "top", "0.4")).unwrap();
    assert_eq!(
        s.instruments[1].contact_law,
        Some(ContactLaw::Coulomb { mu: 0.4 })
    );
    assert_eq!(s.instruments[0].contact_law, None);
    let world = World::new(
        s.model,
        false,
        Vec::new(),
        s.instruments,
        ContactSettings::default(),
    );
    assert_eq!(world.contact_law(1), Some(ContactLaw::Coulomb { mu: 0.4 }));
    assert_eq!(world.contact_law(0), Some(ContactLaw::Stick));
    assert_eq!(world.contact_law(2), None);
    let s = parse2(&with(&text2, "top", "\"stick\"")).unwrap();
    assert_eq!(s.instruments[1].contact_law, Some(ContactLaw::Stick));
    for bad in ["-0.2", "\"slip\"", "nan", "inf"] {
        let e = parse2(&with(&text2, "top", bad)).err().unwrap();
        assert!(e.contains("friction"), "{bad}: {e}");
    }
    // 3D
    let text3 =
        std::fs::read_to_string(root.join("config/scenes3d/box-push-sweets1-slab.toml")).unwrap();
    let parse3 = |t: &str| -> Result<rheograsp::scene::run3d::Scene3dSetup, String> {
        let cfg: Scene3dConfig = toml::from_str(t).map_err(|e| e.to_string())?;
        resolve_scene3d(cfg, "f.toml", &root.join("config/scenes3d")).map_err(|e| e.to_string())
    };
    let s = parse3(&with(&text3, "pusher", "0")).unwrap();
    assert_eq!(
        s.instruments[0].contact_law,
        Some(ContactLaw::Coulomb { mu: 0.0 })
    );
    let e = parse3(&with(&text3, "pusher", "-1")).err().unwrap();
    assert!(e.contains("friction"), "{e}");
    // the world API validates too
    let mut world = World::new(
        block_2d(0.02, 0.01, 2, 1),
        false,
        Vec::new(),
        vec![floor_2d(0.02)],
        settings(),
    );
    assert!(world
        .set_contact_law(0, ContactLaw::Coulomb { mu: -1.0 })
        .is_err());
    assert!(world
        .set_contact_law(0, ContactLaw::Coulomb { mu: f64::NAN })
        .is_err());
    assert!(world.set_contact_law(1, ContactLaw::Stick).is_err());
}

/// The defaults are what the docs say: sticking law for every instrument,
/// stick speed 1e-5 m/s, and a new contact sticks.
#[test]
fn contact_settings_defaults_match_the_docs() {
    let s = ContactSettings::default();
    assert_eq!(s.law, ContactLaw::Stick);
    assert_eq!(s.stick_speed, 1e-5);
    assert_eq!(s.release_force, 0.0);
    assert_eq!(ContactLaw::default(), ContactLaw::Stick);
    assert_eq!(StickSlip::default(), StickSlip::Stick);
    assert_eq!(floor_2d(0.02).contact_law, None);
}

/// The plate itself tilted (instrument rotated by −θ, block meshed on it,
/// vertical gravity): normal rows with both components, on both solution
/// paths (Cauchy: superposition; co-rotational: KKT, where the rows are
/// rebuilt as anchors move). The CM acceleration along the plate is
/// g (sin θ − μ cos θ) within 3 % (measured 1.75487 vs 1.75487 m/s² on
/// both). Broken on purpose: with the friction direction flipped in the
/// engine a = 7.02 m/s² and the test fails.
#[test]
fn world_block_on_rotated_plate_both_paths() {
    let (w, hgt) = (0.02, 0.01);
    let (mu, th) = (0.3, 0.5f64.atan());
    let (c, s) = (th.cos(), th.sin());
    // rotation by α = −θ
    let rot = |x: f64, y: f64| (c * x + s * y, -s * x + c * y);
    for strain in [
        rheograsp::fem::StrainMeasure::Cauchy,
        rheograsp::fem::StrainMeasure::Corotational,
    ] {
        let mut mesh = rectangle(w, hgt, 8, 4, DiagonalPattern::Right).unwrap();
        for p in mesh.nodes.iter_mut() {
            let (x, y) = rot(p[0], p[1]);
            p[0] = x;
            p[1] = y;
        }
        let opts = ModelOptions {
            strain,
            ..options()
        };
        let model = FeModel::new(mesh, vec![block_material()], vec![RHO], opts).unwrap();
        let masses = node_masses(&model);
        let (px, py) = rot(w / 2.0, -0.01);
        let spec = ShapeSpec {
            shape: InstrumentShape::Box,
            width: Some(2.0),
            height: Some(0.02),
            radius: None,
            length: None,
            points: None,
            segments: 48,
        };
        let wp = vec![Waypoint {
            t: 0.0,
            x: px,
            y: py,
            angle: -th,
        }];
        let plate = Instrument::new(
            "plate",
            spec,
            InstrumentPath::new("plate", wp).unwrap(),
            None,
            false,
        )
        .unwrap()
        .with_contact_law(ContactLaw::Coulomb { mu });
        let mut world = World::new(model, false, Vec::new(), vec![plate], settings());
        let h = 1e-3;
        let v_t = |w: &World<2>| cm_velocity(w, &masses, 0) * c - cm_velocity(w, &masses, 1) * s;
        let mut v_a = 0.0;
        let mut out = None;
        for k in 0..200 {
            if k == 50 {
                v_a = v_t(&world);
            }
            let o = world.step(h, &StepInputs::default()).unwrap();
            assert!(o.settled);
            out = Some(o);
        }
        let a = (v_t(&world) - v_a) / 0.15;
        let a_cf = G * (s - mu * c);
        let wr = &out.unwrap().wrenches[0];
        println!(
            "{strain:?}: a = {a:.5} m/s² (closed form {a_cf:.5}), slipping {}/{}",
            wr.slipping, wr.contacts
        );
        assert!(
            (a - a_cf).abs() < 0.03 * a_cf,
            "{strain:?}: a = {a}, closed form {a_cf}"
        );
        assert!(wr.slipping == wr.contacts && wr.contacts > 0);
        assert!((wr.tangential_magnitude - mu * wr.normal).abs() < 1e-6 * mu * wr.normal);
    }
}
