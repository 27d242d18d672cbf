//! Calculation-based model force and final shape (thesis Eqs. 5.4, 5.5, 5.2,
//! 2.20, 2.21, 2.27) and their derivatives.

use crate::rheology::dual::{FiveElement1d, FiveElementParams, Kappa};

/// Push–hold protocol data needed by the closed forms.
#[derive(Debug, Clone, Copy)]
pub struct Push {
    /// Pusher velocity v (m/s).
    pub v: f64,
    /// Push time t_p (s).
    pub t_push: f64,
    /// Hold time t_h (s).
    pub t_hold: f64,
    /// Force factor k(γ) (m), see [`super::fields::UnitField::k`].
    pub k: f64,
    /// Dashpot c3 (Pa·s).
    pub c3: f64,
}

/// Contribution g(t) of one Maxwell branch (E, c) to σ1D (Pa·m) and ∂g/∂a,
/// a = E/c: while pushing g = c v (1 − e^{−a t}) (Eq. 2.20), while holding
/// g = c v (1 − e^{−a t_p}) e^{−a (t − t_p)} (Eq. 2.21).
#[inline]
fn branch(e: f64, c: f64, v: f64, tp: f64, t: f64) -> (f64, f64) {
    let a = e / c;
    if t <= tp {
        let x = (-a * t).exp();
        (c * v * (1.0 - x), c * v * t * x)
    } else {
        let xp = (-a * tp).exp();
        let xh = (-a * (t - tp)).exp();
        let g = c * v * (1.0 - xp) * xh;
        let dg = c * v * (tp * xp * xh - (1.0 - xp) * (t - tp) * xh);
        (g, dg)
    }
}

/// Model bottom force F(t) = k σ1D(t) (N) for branches `p` = [E1, E2, c1, c2]
/// (Eqs. 5.4, 5.5; c3 v added while pushing).
pub fn force(push: &Push, p: &[f64; 4], t: f64) -> f64 {
    let (g1, _) = branch(p[0], p[2], push.v, push.t_push, t);
    let (g2, _) = branch(p[1], p[3], push.v, push.t_push, t);
    let dash = if t <= push.t_push {
        push.c3 * push.v
    } else {
        0.0
    };
    push.k * (g1 + g2 + dash)
}

/// F(t) and its derivatives with respect to (ln E1, ln E2, ln c1, ln c2).
pub fn force_and_log_gradient(push: &Push, p: &[f64; 4], t: f64) -> (f64, [f64; 4]) {
    let mut grad = [0.0; 4];
    let mut sum = if t <= push.t_push {
        push.c3 * push.v
    } else {
        0.0
    };
    for i in 0..2 {
        let (e, c) = (p[i], p[2 + i]);
        let a = e / c;
        let (g, dg) = branch(e, c, push.v, push.t_push, t);
        sum += g;
        grad[i] = push.k * a * dg; // ∂/∂ln E = a ∂g/∂a
        grad[2 + i] = push.k * (g - a * dg); // ∂/∂ln c = g − a ∂g/∂a
    }
    (push.k * sum, grad)
}

/// ∫₀^{t_r} F dt by the trapezoid rule over samples with t ≤ t_r, the
/// segment [0, t_first] taken as a triangle from F(0) = 0 and the segment
/// [t_last, t_r] at the last value.
pub fn force_integral(t: &[f64], f: &[f64], t_release: f64) -> f64 {
    let mut s = 0.0;
    let mut last: Option<(f64, f64)> = None;
    for (&ti, &fi) in t.iter().zip(f) {
        if ti > t_release + 1e-9 {
            break;
        }
        match last {
            None => s += 0.5 * ti * fi,
            Some((tl, fl)) => s += 0.5 * (ti - tl) * (fi + fl),
        }
        last = Some((ti, fi));
    }
    if let Some((tl, fl)) = last {
        s += (t_release - tl).max(0.0) * fl;
    }
    s
}

/// Closed-form ∫₀^{t_p+t_h} F dt (N·s) of the model force:
/// k [Σ_i c_i v (t_p − (1 − e^{−a_i t_p})/a_i + (1 − e^{−a_i t_p})(1 − e^{−a_i t_h})/a_i) + c3 v t_p].
pub fn model_force_integral(push: &Push, p: &[f64; 4]) -> f64 {
    let (v, tp, th) = (push.v, push.t_push, push.t_hold);
    let mut s = push.c3 * v * tp;
    for i in 0..2 {
        let (e, c) = (p[i], p[2 + i]);
        let a = e / c;
        let xp = 1.0 - (-a * tp).exp();
        let xh = 1.0 - (-a * th).exp();
        s += c * v * (tp - xp / a + xp * xh / a);
    }
    push.k * s
}

/// Top displacement s (m, positive down) of the whole-field recovery
/// u(t) = s(t) û, `t_recover` s after release (∞ allowed), for loading
/// branches `p` = [E1, E2, c1_load, c2_load] and unloading viscosities
/// `c_unload`, switched at release (Eqs. 2.27, 5.2, 5.6 with the 1D model of
/// `rheology::dual`). None if a parameter is invalid.
pub fn final_displacement(
    push: &Push,
    p: &[f64; 4],
    c_unload: [f64; 2],
    t_recover: f64,
) -> Option<f64> {
    let params = FiveElementParams::from_load_unload(
        p[0],
        p[1],
        p[2],
        c_unload[0],
        p[3],
        c_unload[1],
        push.c3,
    );
    let m = FiveElement1d::new(params).ok()?;
    if t_recover.is_infinite() {
        return m
            .residual_strain(push.v, push.t_push, push.t_hold, true)
            .ok();
    }
    let state = m.push_hold_state(push.v, push.t_push, push.t_push + push.t_hold);
    let rec = m.recover(&state, t_recover, Kappa::Unload).ok()?;
    Some(rec.strain)
}
