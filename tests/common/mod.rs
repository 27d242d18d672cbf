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
