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
