//! Helpers shared by the integration tests (independent re-implementations
//! of thesis formulas; nothing here calls the code under test's assembly).
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector};
use rheograsp::fem::{FeModel, ModelOptions};
use rheograsp::material::FiveElement;
use rheograsp::mesh::structured::{rectangle, DiagonalPattern};
use rheograsp::trial::protocol::{IntegratorKind, IntegratorSettings, ProtocolSpec, PushMode};

/// Thesis Eqs. 3.12–3.13: the element connection matrices J_λ, J_μ of a
/// triangle (i, j, k) with coordinates (ξ, η), thickness h, written out from
/// the A, B, C blocks (the garbled third block row of J_μ rebuilt by the
/// pattern of the other rows).
pub fn thesis_element_j(p: [[f64; 2]; 3], h: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let xi = [p[0][0], p[1][0], p[2][0]];
    let eta = [p[0][1], p[1][1], p[2][1]];
    let area =
        0.5 * (xi[0] * (eta[1] - eta[2]) + xi[1] * (eta[2] - eta[0]) + xi[2] * (eta[0] - eta[1]));
    // pair (a, b) for node i -> (j, k), node j -> (k, i), node k -> (i, j)
    let pair = [(1usize, 2usize), (2, 0), (0, 1)];
    let mut jl = DMatrix::zeros(6, 6);
    let mut jm = DMatrix::zeros(6, 6);
    for r in 0..3 {
        for c in 0..3 {
            let (i, j) = pair[r];
            let (l, m) = pair[c];
            let de_ij = eta[i] - eta[j];
            let de_lm = eta[l] - eta[m];
            let dx_ij = xi[i] - xi[j];
            let dx_lm = xi[l] - xi[m];
            let a = [
                [de_ij * de_lm, -de_ij * dx_lm],
                [-dx_ij * de_lm, dx_ij * dx_lm],
            ];
            let b = [[de_ij * de_lm, 0.0], [0.0, dx_ij * dx_lm]];
            let cc = [
                [dx_ij * dx_lm, -dx_ij * de_lm],
                [-de_ij * dx_lm, de_ij * de_lm],
            ];
            for s in 0..2 {
                for t in 0..2 {
                    jl[(2 * r + s, 2 * c + t)] = h / (4.0 * area) * a[s][t];
                    jm[(2 * r + s, 2 * c + t)] = h / (4.0 * area) * (2.0 * b[s][t] + cc[s][t]);
                }
            }
        }
    }
    (jl, jm)
}

/// Global dense M_γ = γ_λ J_λ + γ_μ J_μ (Eq. 5.2) assembled from
/// [`thesis_element_j`].
pub fn thesis_m_gamma(model: &FeModel<2>, gamma: f64, h: f64) -> DMatrix<f64> {
    let n = model.n_dofs();
    let gl = gamma / ((1.0 + gamma) * (1.0 - 2.0 * gamma));
    let gm = 1.0 / (2.0 * (1.0 + gamma));
    let mut m = DMatrix::zeros(n, n);
    for e in model.mesh.element_iter() {
        let p = [0, 1, 2].map(|a| [model.mesh.nodes[e[a]][0], model.mesh.nodes[e[a]][1]]);
        let (jl, jm) = thesis_element_j(p, h);
        for a in 0..3 {
            for b in 0..3 {
                for s in 0..2 {
                    for t in 0..2 {
                        m[(e[a] * 2 + s, e[b] * 2 + t)] +=
                            gl * jl[(2 * a + s, 2 * b + t)] + gm * jm[(2 * a + s, 2 * b + t)];
                    }
                }
            }
        }
    }
    m
}

/// Quasi-static push field and bottom-force factor for a full-top push:
/// solve M_γ v̂ = 0 on the free dofs with bottom dofs 0 and pushed dofs
/// (0, −1); k = Σ over bottom nodes of the upward reaction −(M_γ v̂)_y.
/// Returns (k, v̂). Dense LU, independent of the library's sparse solver.
pub fn quasi_static_field(
    model: &FeModel<2>,
    m: &DMatrix<f64>,
    pushed: &[usize],
) -> (f64, DVector<f64>) {
    let n = model.n_dofs();
    let bottom = model.mesh.node_set("bottom");
    let mut fixed = vec![None; n];
    for &b in bottom {
        fixed[2 * b] = Some(0.0);
        fixed[2 * b + 1] = Some(0.0);
    }
    for &p in pushed {
        fixed[2 * p] = Some(0.0);
        fixed[2 * p + 1] = Some(-1.0);
    }
    let free: Vec<usize> = (0..n).filter(|&i| fixed[i].is_none()).collect();
    let mut v = DVector::zeros(n);
    for i in 0..n {
        if let Some(x) = fixed[i] {
            v[i] = x;
        }
    }
    let kff = DMatrix::from_fn(free.len(), free.len(), |a, b| m[(free[a], free[b])]);
    let mut rhs = DVector::zeros(free.len());
    for (a, &i) in free.iter().enumerate() {
        rhs[a] = -(0..n)
            .filter(|&j| fixed[j].is_some())
            .map(|j| m[(i, j)] * v[j])
            .sum::<f64>();
    }
    let sol = kff.lu().solve(&rhs).expect("free block is regular");
    for (a, &i) in free.iter().enumerate() {
        v[i] = sol[a];
    }
    // equilibrium: f_int + reaction = 0 with f_int = -M_γ v̂ per unit modulus,
    // so the supports supply r = M_γ v̂; k is their upward (y) total
    let r = m * &v;
    let k: f64 = bottom.iter().map(|&b| r[2 * b + 1]).sum();
    (k, v)
}

/// Eq. 2.20/2.21 with the pusher speed as rate: the scalar history whose
/// product with k gives the bottom force (push then hold).
pub fn sigma_1d(m: &FiveElement, v: f64, t_p: f64, t: f64) -> f64 {
    let e = [m.E1, m.E2];
    let c = [m.c1 + m.alpha1, m.c2 + m.alpha2];
    let mut s = 0.0;
    for i in 0..2 {
        let r = e[i] / c[i];
        if t <= t_p {
            s += c[i] * v * (1.0 - (-r * t).exp());
        } else {
            s += c[i] * v * (1.0 - (-r * t_p).exp()) * (-r * (t - t_p)).exp();
        }
    }
    if t <= t_p {
        s += m.c3 * v;
    }
    s
}

/// A rectangle model with one material.
pub fn rect_model(
    w: f64,
    hgt: f64,
    thick: f64,
    mass: f64,
    nx: usize,
    ny: usize,
    mat: FiveElement,
) -> FeModel<2> {
    let mesh = rectangle(w, hgt, nx, ny, DiagonalPattern::Symmetric).unwrap();
    let rho = mass / (w * hgt * thick);
    FeModel::new(
        mesh,
        vec![mat],
        vec![rho],
        ModelOptions {
            thickness: thick,
            ..ModelOptions::default()
        },
    )
    .unwrap()
}

pub fn protocol(v: f64, t_push: f64, t_hold: f64, t_recover: f64) -> ProtocolSpec {
    ProtocolSpec {
        push: PushMode::Top,
        push_width: None,
        velocity: v,
        displacement: None,
        t_push,
        t_hold,
        t_recover,
    }
}

pub fn implicit(dt: Option<f64>) -> IntegratorSettings {
    IntegratorSettings {
        name: IntegratorKind::Implicit,
        dt,
        ..IntegratorSettings::default()
    }
}

pub fn rk4(dt: Option<f64>) -> IntegratorSettings {
    IntegratorSettings {
        name: IntegratorKind::Rk4,
        dt,
        ..IntegratorSettings::default()
    }
}

/// Trapezoidal integral of samples.
pub fn trapz(t: &[f64], y: &[f64]) -> f64 {
    (1..t.len())
        .map(|i| 0.5 * (y[i] + y[i - 1]) * (t[i] - t[i - 1]))
        .sum()
}

/// The thesis's sweets material 1 object (Table 6.2): W, H, T (m), mass (kg).
pub const SWEETS1: (f64, f64, f64, f64) = (0.058, 0.0595, 0.012, 0.05243);

/// Branch stresses σ_1, σ_2 of the 1D parallel five-element model under the
/// push–hold protocol, written from the thesis's Eqs. 2.20 (push, constant
/// rate v) and 2.21 (hold), with the loading viscosities c_i + α_i. The
/// "strain" is the top displacement (rate v), so the stresses are per unit
/// force factor k (N/m). Valid for 0 ≤ t ≤ t_p + t_h.
pub fn branch_stresses_1d(m: &FiveElement, v: f64, t_p: f64, t: f64) -> [f64; 2] {
    let e = [m.E1, m.E2];
    let c = [m.c1 + m.alpha1, m.c2 + m.alpha2];
    let mut s = [0.0; 2];
    for i in 0..2 {
        let r = e[i] / c[i];
        s[i] = if t <= t_p {
            c[i] * v * (1.0 - (-r * t).exp())
        } else {
            c[i] * v * (1.0 - (-r * t_p).exp()) * (-r * (t - t_p)).exp()
        };
    }
    s
}

/// Exact free evolution (total stress σ = 0) of the 1D five-element model
/// over `t` s from displacement `eps0` and branch stresses `s0`, with branch
/// viscosities `c` (c_i + α_i while κ = +1, c_i − α_i after the switch).
///
/// Derivation (as Eq. 2.27): summing the branch laws
/// σ̇_i/E_i + σ_i/c_i = ε̇ weighted by c_i and using σ = σ_1 + σ_2 + c3 ε̇
/// gives Σc ε̇ = σ + Σ (c_i/E_i) σ̇_i, so with σ = 0
/// ε(t) = ε(0) + Σ (c_i/E_i)(σ_i(t) − σ_i(0)) / Σc. The branch stresses
/// obey σ̇ = A σ with A_ij = −E_i/c3 − δ_ij E_i/c_i (from
/// ε̇ = −(σ_1 + σ_2)/c3), solved exactly by the 2×2 matrix exponential
/// (real negative eigenvalues: A = −diag(E)(diag(1/c) + 11ᵀ/c3)).
/// `t = ∞` gives the Eq. 2.27 / 5.2 limit.
pub fn free_evolution_1d(
    m: &FiveElement,
    eps0: f64,
    s0: [f64; 2],
    c: [f64; 2],
    t: f64,
) -> (f64, [f64; 2]) {
    use nalgebra::{Matrix2, Vector2};
    let e = [m.E1, m.E2];
    let sum_c = c[0] + c[1] + m.c3;
    let s = if t.is_infinite() {
        Vector2::zeros()
    } else {
        let a = Matrix2::new(
            -e[0] / m.c3 - e[0] / c[0],
            -e[0] / m.c3,
            -e[1] / m.c3,
            -e[1] / m.c3 - e[1] / c[1],
        );
        let tr = a[(0, 0)] + a[(1, 1)];
        let disc = (tr * tr / 4.0 - a.determinant()).sqrt();
        let l = [tr / 2.0 - disc, tr / 2.0 + disc];
        // Sylvester: e^{At} = Σ_k e^{l_k t} (A − l_j I)/(l_k − l_j)
        let id = Matrix2::identity();
        let exp_at = (a - id * l[1]) * ((l[0] * t).exp() / (l[0] - l[1]))
            + (a - id * l[0]) * ((l[1] * t).exp() / (l[1] - l[0]));
        exp_at * Vector2::new(s0[0], s0[1])
    };
    let eps = eps0 + (c[0] / e[0] * (s[0] - s0[0]) + c[1] / e[1] * (s[1] - s0[1])) / sum_c;
    (eps, [s[0], s[1]])
}

/// Loading (κ = +1) and unloading (κ = −1) branch viscosities.
pub fn viscosities(m: &FiveElement) -> ([f64; 2], [f64; 2]) {
    (
        [m.c1 + m.alpha1, m.c2 + m.alpha2],
        [m.c1 - m.alpha1, m.c2 - m.alpha2],
    )
}

/// Top displacement (m, positive down) of the 1D five-element model
/// `t_rec` s after a push (rate v for t_p) and a hold t_h, released into
/// free recovery with the unloading viscosities (κ = −1 at release,
/// Eq. 2.31); see [`free_evolution_1d`].
pub fn free_recovery_1d(m: &FiveElement, v: f64, t_p: f64, t_h: f64, t_rec: f64) -> f64 {
    let s0 = branch_stresses_1d(m, v, t_p, t_p + t_h);
    free_evolution_1d(m, v * t_p, s0, viscosities(m).1, t_rec).0
}

/// Branch stresses while the top is pulled back at speed `v_r` (rate −v_r,
/// loading viscosities) for `tau` s from branch stresses `s0`: the exact
/// solution of σ̇_i + σ_i/τ_i = −E_i v_r (Eq. 2.20 with a negative rate on
/// top of the decaying initial stress).
pub fn retract_branches_1d(m: &FiveElement, s0: [f64; 2], v_r: f64, tau: f64) -> [f64; 2] {
    let e = [m.E1, m.E2];
    let c = viscosities(m).0;
    let mut s = [0.0; 2];
    for i in 0..2 {
        let x = (-e[i] / c[i] * tau).exp();
        s[i] = s0[i] * x - c[i] * v_r * (1.0 - x);
    }
    s
}

/// Top displacement (m, positive down) of the 1D model at `t_end` after a
/// glued retraction and its loss: pushed to `eps_pushed` (m) with branch
/// stresses `s_r` at the start `t_r` of
/// a retraction at speed `v_r`, glued until `loss − dt` (the last glued
/// step end), one free step with the loading viscosities (κ = +1 in the
/// step of the loss), then the unloading ones (κ = −1 from the switch).
#[allow(clippy::too_many_arguments)]
pub fn dent_after_glued_retraction(
    m: &FiveElement,
    eps_pushed: f64,
    s_r: [f64; 2],
    v_r: f64,
    t_r: f64,
    loss: f64,
    dt: f64,
    t_end: f64,
) -> f64 {
    let (c_load, c_unload) = viscosities(m);
    let t_glued = loss - dt;
    let sg = retract_branches_1d(m, s_r, v_r, t_glued - t_r);
    let eg = eps_pushed - v_r * (t_glued - t_r);
    let (e1, s1) = free_evolution_1d(m, eg, sg, c_load, dt);
    free_evolution_1d(m, e1, s1, c_unload, t_end - loss).0
}

/// Time τ* after the start of a retraction at speed `v_r` (glued top) at
/// which the 1D force σ₁ = σ_1 + σ_2 − c3 v_r first reaches zero: where a
/// full-top pusher that can only push loses contact. Bisection on
/// [0, tau_max]; None if σ₁ stays positive.
pub fn retraction_loss_time_1d(
    m: &FiveElement,
    s0: [f64; 2],
    v_r: f64,
    tau_max: f64,
) -> Option<f64> {
    let f = |tau: f64| {
        let s = retract_branches_1d(m, s0, v_r, tau);
        s[0] + s[1] - m.c3 * v_r
    };
    if f(0.0) <= 0.0 {
        return Some(0.0);
    }
    if f(tau_max) > 0.0 {
        return None;
    }
    let (mut lo, mut hi) = (0.0, tau_max);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

/// Closed-form ∫_0^{t_p+t_h} σ₁ dt of the 1D model (per unit k), from
/// integrating Eqs. 2.20, 2.21 term by term (dashpot c3 v while pushing).
pub fn stress_integral_1d(m: &FiveElement, v: f64, t_p: f64, t_h: f64) -> f64 {
    let e = [m.E1, m.E2];
    let c = [m.c1 + m.alpha1, m.c2 + m.alpha2];
    let mut s = m.c3 * v * t_p;
    for i in 0..2 {
        let tau = c[i] / e[i];
        let x = 1.0 - (-t_p / tau).exp();
        s += c[i] * v * (t_p - tau * x) + c[i] * v * x * tau * (1.0 - (-t_h / tau).exp());
    }
    s
}

/// Barycentric interpolation of a nodal field `u` (2 dofs per node) of a
/// triangle mesh at point `p`; None outside the mesh.
pub fn interpolate_2d(model: &FeModel<2>, u: &[f64], p: [f64; 2]) -> Option<[f64; 2]> {
    for e in model.mesh.element_iter() {
        let x = [0, 1, 2].map(|a| model.mesh.nodes[e[a]]);
        let det =
            (x[1][0] - x[0][0]) * (x[2][1] - x[0][1]) - (x[2][0] - x[0][0]) * (x[1][1] - x[0][1]);
        let l1 =
            ((p[0] - x[0][0]) * (x[2][1] - x[0][1]) - (x[2][0] - x[0][0]) * (p[1] - x[0][1])) / det;
        let l2 =
            ((x[1][0] - x[0][0]) * (p[1] - x[0][1]) - (p[0] - x[0][0]) * (x[1][1] - x[0][1])) / det;
        let l = [1.0 - l1 - l2, l1, l2];
        if l.iter().all(|&w| w > -1e-9) {
            let mut r = [0.0; 2];
            for a in 0..3 {
                for k in 0..2 {
                    r[k] += l[a] * u[2 * e[a] + k];
                }
            }
            return Some(r);
        }
    }
    None
}

/// The energy terms of a contact run, one entry per step end (J): what the
/// energy-balance tests reconstruct from a displacement history.
pub struct EnergySeries<'a> {
    pub t: &'a [f64],
    /// Work of the instruments on the object up to t.
    pub work: &'a [f64],
    /// Work of gravity up to t.
    pub work_gravity: &'a [f64],
    /// Energy in the Maxwell springs at t.
    pub spring: &'a [f64],
    /// Dissipated by the dashpots up to t.
    pub dissipated: &'a [f64],
    /// Kinetic energy at t.
    pub kinetic: &'a [f64],
}

/// One phase of an energy balance.
#[derive(Debug, Clone, Copy)]
pub struct PhaseBalance {
    pub t0: f64,
    pub t1: f64,
    /// Change of W + W_g − spring − dissipated − kinetic over the phase (J).
    pub imbalance: f64,
    /// The largest |change| of W, dissipated, spring, W_g over the phase (J).
    pub scale: f64,
}

impl EnergySeries<'_> {
    /// W + W_g − spring − dissipated − kinetic at step end k (J).
    pub fn balance(&self, k: usize) -> f64 {
        self.work[k] + self.work_gravity[k] - self.spring[k] - self.dissipated[k] - self.kinetic[k]
    }

    /// The phases from step end `k_start` to each of `cuts` (sorted times;
    /// empty phases skipped).
    pub fn phases(&self, cuts: &[f64], k_start: usize) -> Vec<PhaseBalance> {
        let mut out = Vec::new();
        let mut k0 = k_start;
        for &c in cuts {
            let k1 = self.t.iter().position(|&t| t >= c - 1e-9).unwrap();
            if k1 <= k0 {
                continue;
            }
            let d = |v: &[f64]| v[k1] - v[k0];
            let scale = d(self.work)
                .abs()
                .max(d(self.dissipated))
                .max(d(self.spring).abs())
                .max(d(self.work_gravity).abs());
            out.push(PhaseBalance {
                t0: self.t[k0],
                t1: self.t[k1],
                imbalance: self.balance(k1) - self.balance(k0),
                scale,
            });
            k0 = k1;
        }
        out
    }
}
