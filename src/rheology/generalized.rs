//! Generalized serial (Fig. 2.3) and parallel (Fig. 2.4) models and the
//! coefficients of their constitutive laws (Eqs. 2.5–2.19, Table 2.1).
//!
//! Notation: the model has n Kelvin elements (serial) or n Maxwell branches
//! (parallel) with moduli (E_i, c_i) and rates r_i = E_i/c_i, plus the extra
//! element numbered n+1 (a dashpot c_{n+1}, or for the serial type 2 a
//! Maxwell element (E_{n+1}, c_{n+1})).
//!
//! * A_i (Eqs. 2.5, 2.6): Π_{i=1}^{n} (s + r_i) = Σ_{i=0}^{n} A_i sⁱ, i.e. A_n = 1
//!   and A_{n−k} is the k-th elementary symmetric polynomial of the r_i. (The
//!   double and triple sums printed in Eq. 2.6 run over ordered index tuples
//!   and would count each product k! times; the polynomial definition 2.5 is
//!   the authoritative one and is what is implemented.)
//! * B_{i,k} (Eqs. 2.8, 2.9): Π_{j≠i} (s + r_j) = Σ_{k=0}^{n−1} B_{i,k} s^{n−1−k},
//!   B_{i,0} = 1.
//! * Serial type 1 (Eq. 2.12): Σ_{i=1}^{n+1} A_{i−1} dⁱε/dtⁱ = Σ_{j=0}^{n} B^{s1}_j dʲσ/dtʲ,
//!   B^{s1}_{n−k} = Σ_i B_{i,k}/c_i + A_{n−k}/c_{n+1} (k < n), B^{s1}_0 = A_0/c_{n+1} (2.11).
//! * Serial type 2 (Eq. 2.13): same strain side, Σ_{j=0}^{n+1} B^{s2}_j dʲσ/dtʲ,
//!   B^{s2}_j = B^{s1}_j + A_{j−1}/E_{n+1} (A_{−1} := 0), B^{s2}_{n+1} = 1/E_{n+1} (2.14).
//! * Parallel type 1 (Eq. 2.16): Σ_{i=0}^{n} A_i dⁱσ/dtⁱ = Σ_{j=1}^{n+1} B^{p1}_j dʲε/dtʲ,
//!   B^{p1}_{n−k} = Σ_i B_{i,k} E_i + A_{n−k−1} c_{n+1}, B^{p1}_{n+1} = c_{n+1} (2.17).
//! * Parallel type 2 (Eq. 2.18): Σ_{j=1}^{n} B^{p2}_j dʲε/dtʲ,
//!   B^{p2}_{n−k} = Σ_i B_{i,k} E_i (2.19).
//!
//! All coefficient vectors are returned in ascending derivative order
//! (`v[j]` multiplies the j-th derivative), ready for [`ConstitutiveLaw`].

use super::elements::{Kelvin, Maxwell, Viscous};
use super::law::ConstitutiveLaw;
use super::RheologyError;
use nalgebra::Complex;

/// Coefficients A_0, …, A_n of Π_{i=1}^{n} (s + r_i) (Eqs. 2.5, 2.6), in
/// ascending order: `a[i]` = A_i, `a[n]` = 1. For n = 0 the result is `[1]`.
pub fn a_coefficients(r: &[f64]) -> Vec<f64> {
    let mut p = vec![1.0];
    for &ri in r {
        let mut q = vec![0.0; p.len() + 1];
        for (k, &pk) in p.iter().enumerate() {
            q[k] += pk * ri;
            q[k + 1] += pk;
        }
        p = q;
    }
    p
}

/// Table of B_{i,k} (Eqs. 2.8, 2.9): `table[i][k]` = B_{i+1,k} (0-based i),
/// the coefficient of s^{n−1−k} in Π_{j≠i} (s + r_j); `table[i][0]` = 1 and
/// `table[i][n−1]` = Π_{j≠i} r_j.
pub fn b_coefficient_table(r: &[f64]) -> Vec<Vec<f64>> {
    (0..r.len())
        .map(|i| {
            let others: Vec<f64> = r
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, &x)| x)
                .collect();
            a_coefficients(&others).into_iter().rev().collect()
        })
        .collect()
}

/// Σ_i w_i B_{i, n−j} for 1 ≤ j ≤ n (0 otherwise): the common sum in
/// Eqs. 2.11, 2.14, 2.17, 2.19.
fn weighted_b(table: &[Vec<f64>], w: &[f64], j: usize) -> f64 {
    let n = table.len();
    if j == 0 || j > n {
        return 0.0;
    }
    table.iter().zip(w).map(|(b, wi)| wi * b[n - j]).sum()
}

/// Generalized serial model of type 1 (Fig. 2.3a): n Kelvin elements and one
/// viscous element c_{n+1} in series (Eq. 2.2).
#[derive(Debug, Clone, PartialEq)]
pub struct SerialType1 {
    kelvin: Vec<Kelvin>,
    dashpot: Viscous,
}

impl SerialType1 {
    /// Model from validated elements (n = `kelvin.len()` may be 0: a dashpot).
    pub fn new(kelvin: Vec<Kelvin>, dashpot: Viscous) -> Self {
        Self { kelvin, dashpot }
    }
    /// Model from moduli: Kelvin elements (E_i Pa, c_i Pa·s) and the dashpot
    /// c_{n+1} (Pa·s); all finite and > 0.
    pub fn from_moduli(kelvin: &[(f64, f64)], c_last: f64) -> Result<Self, RheologyError> {
        Ok(Self::new(
            kelvin
                .iter()
                .map(|&(e, c)| Kelvin::new(e, c))
                .collect::<Result<_, _>>()?,
            Viscous::new(c_last)?,
        ))
    }
    /// The Kelvin elements.
    pub fn kelvin(&self) -> &[Kelvin] {
        &self.kelvin
    }
    /// The serial dashpot c_{n+1}.
    pub fn dashpot(&self) -> Viscous {
        self.dashpot
    }
    /// Rates r_i = E_i/c_i (1/s) of the Kelvin elements.
    pub fn rates(&self) -> Vec<f64> {
        self.kelvin.iter().map(Kelvin::rate).collect()
    }
    /// A_0..A_n (Eq. 2.5), ascending.
    pub fn a(&self) -> Vec<f64> {
        a_coefficients(&self.rates())
    }
    /// B^{s1}_0..B^{s1}_n (Eq. 2.11), ascending (length n+1).
    pub fn b_s1(&self) -> Vec<f64> {
        let r = self.rates();
        let a = a_coefficients(&r);
        let table = b_coefficient_table(&r);
        let inv_c: Vec<f64> = self.kelvin.iter().map(|k| 1.0 / k.c()).collect();
        let c_last = self.dashpot.c();
        (0..=r.len())
            .map(|j| weighted_b(&table, &inv_c, j) + a[j] / c_last)
            .collect()
    }
    /// Constitutive law (Eq. 2.12): stress = B^{s1}, strain = [0, A_0, …, A_n].
    pub fn law(&self) -> ConstitutiveLaw {
        let mut strain = vec![0.0];
        strain.extend(self.a());
        ConstitutiveLaw {
            stress: self.b_s1(),
            strain,
        }
    }
    /// Creep compliance in the Laplace domain (Eq. 2.4),
    /// J(s) = Σ_i 1/(c_i (s + r_i)) + 1/(c_{n+1} s) (1/Pa).
    pub fn compliance(&self, s: Complex<f64>) -> Complex<f64> {
        self.kelvin
            .iter()
            .map(|k| 1.0 / ((s + k.rate()) * k.c()))
            .sum::<Complex<f64>>()
            + 1.0 / (s * self.dashpot.c())
    }
}

/// Generalized serial model of type 2 (Fig. 2.3b): n Kelvin elements and one
/// Maxwell element (E_{n+1}, c_{n+1}) in series.
#[derive(Debug, Clone, PartialEq)]
pub struct SerialType2 {
    kelvin: Vec<Kelvin>,
    maxwell: Maxwell,
}

impl SerialType2 {
    /// Model from validated elements (n = `kelvin.len()` may be 0: a Maxwell element).
    pub fn new(kelvin: Vec<Kelvin>, maxwell: Maxwell) -> Self {
        Self { kelvin, maxwell }
    }
    /// Model from moduli: Kelvin elements (E_i Pa, c_i Pa·s) and the serial
    /// Maxwell element (E_{n+1} Pa, c_{n+1} Pa·s); all finite and > 0.
    pub fn from_moduli(
        kelvin: &[(f64, f64)],
        e_last: f64,
        c_last: f64,
    ) -> Result<Self, RheologyError> {
        Ok(Self::new(
            kelvin
                .iter()
                .map(|&(e, c)| Kelvin::new(e, c))
                .collect::<Result<_, _>>()?,
            Maxwell::new(e_last, c_last)?,
        ))
    }
    /// The Kelvin elements.
    pub fn kelvin(&self) -> &[Kelvin] {
        &self.kelvin
    }
    /// The serial Maxwell element (E_{n+1}, c_{n+1}).
    pub fn maxwell(&self) -> Maxwell {
        self.maxwell
    }
    /// Rates r_i = E_i/c_i (1/s) of the Kelvin elements.
    pub fn rates(&self) -> Vec<f64> {
        self.kelvin.iter().map(Kelvin::rate).collect()
    }
    /// A_0..A_n (Eq. 2.5), ascending.
    pub fn a(&self) -> Vec<f64> {
        a_coefficients(&self.rates())
    }
    /// B^{s2}_0..B^{s2}_{n+1} (Eq. 2.14), ascending (length n+2).
    pub fn b_s2(&self) -> Vec<f64> {
        let r = self.rates();
        let a = a_coefficients(&r);
        let table = b_coefficient_table(&r);
        let inv_c: Vec<f64> = self.kelvin.iter().map(|k| 1.0 / k.c()).collect();
        let (e_last, c_last) = (self.maxwell.e(), self.maxwell.c());
        (0..=r.len() + 1)
            .map(|j| {
                let a_j = a.get(j).copied().unwrap_or(0.0);
                let a_jm1 = if j == 0 { 0.0 } else { a[j - 1] };
                weighted_b(&table, &inv_c, j) + a_j / c_last + a_jm1 / e_last
            })
            .collect()
    }
    /// Constitutive law (Eq. 2.13): stress = B^{s2}, strain = [0, A_0, …, A_n].
    pub fn law(&self) -> ConstitutiveLaw {
        let mut strain = vec![0.0];
        strain.extend(self.a());
        ConstitutiveLaw {
            stress: self.b_s2(),
            strain,
        }
    }
    /// Laplace-domain compliance
    /// J(s) = Σ_i 1/(c_i (s + r_i)) + 1/(c_{n+1} s) + 1/E_{n+1} (1/Pa).
    pub fn compliance(&self, s: Complex<f64>) -> Complex<f64> {
        self.kelvin
            .iter()
            .map(|k| 1.0 / ((s + k.rate()) * k.c()))
            .sum::<Complex<f64>>()
            + 1.0 / (s * self.maxwell.c())
            + 1.0 / self.maxwell.e()
    }
}

/// Generalized parallel model of type 1 (Fig. 2.4a): n Maxwell branches and
/// one viscous element c_{n+1} in parallel (Eq. 2.15). n = 2 is the parallel
/// five-element model.
#[derive(Debug, Clone, PartialEq)]
pub struct ParallelType1 {
    maxwell: Vec<Maxwell>,
    dashpot: Viscous,
}

impl ParallelType1 {
    /// Model from validated elements (n = `maxwell.len()` may be 0: a dashpot).
    pub fn new(maxwell: Vec<Maxwell>, dashpot: Viscous) -> Self {
        Self { maxwell, dashpot }
    }
    /// Model from moduli: Maxwell branches (E_i Pa, c_i Pa·s) and the
    /// parallel dashpot c_{n+1} (Pa·s); all finite and > 0.
    pub fn from_moduli(maxwell: &[(f64, f64)], c_last: f64) -> Result<Self, RheologyError> {
        Ok(Self::new(
            maxwell
                .iter()
                .map(|&(e, c)| Maxwell::new(e, c))
                .collect::<Result<_, _>>()?,
            Viscous::new(c_last)?,
        ))
    }
    /// The Maxwell branches.
    pub fn maxwell(&self) -> &[Maxwell] {
        &self.maxwell
    }
    /// The parallel dashpot c_{n+1}.
    pub fn dashpot(&self) -> Viscous {
        self.dashpot
    }
    /// Relaxation rates r_i = E_i/c_i (1/s) of the branches.
    pub fn rates(&self) -> Vec<f64> {
        self.maxwell.iter().map(Maxwell::rate).collect()
    }
    /// Σ_{i=1}^{n+1} c_i (Pa·s), the sum that fixes the residual strain (Eq. 2.27).
    pub fn viscous_sum(&self) -> f64 {
        self.maxwell.iter().map(Maxwell::c).sum::<f64>() + self.dashpot.c()
    }
    /// A_0..A_n (Eq. 2.5), ascending.
    pub fn a(&self) -> Vec<f64> {
        a_coefficients(&self.rates())
    }
    /// B^{p1} (Eq. 2.17) indexed by derivative order: length n+2, `v[0]` = 0
    /// (no B_0 term), `v[j]` = B^{p1}_j for 1 ≤ j ≤ n+1.
    pub fn b_p1(&self) -> Vec<f64> {
        let r = self.rates();
        let a = a_coefficients(&r);
        let table = b_coefficient_table(&r);
        let e: Vec<f64> = self.maxwell.iter().map(Maxwell::e).collect();
        let c_last = self.dashpot.c();
        (0..=r.len() + 1)
            .map(|j| {
                if j == 0 {
                    0.0
                } else {
                    weighted_b(&table, &e, j) + a[j - 1] * c_last
                }
            })
            .collect()
    }
    /// Constitutive law (Eq. 2.16): stress = A, strain = B^{p1}.
    pub fn law(&self) -> ConstitutiveLaw {
        ConstitutiveLaw {
            stress: self.a(),
            strain: self.b_p1(),
        }
    }
    /// Laplace-domain relaxation modulus G(s) = Σ_i E_i s/(s + r_i) + c_{n+1} s (Pa).
    pub fn modulus(&self, s: Complex<f64>) -> Complex<f64> {
        self.maxwell
            .iter()
            .map(|m| s * m.e() / (s + m.rate()))
            .sum::<Complex<f64>>()
            + s * self.dashpot.c()
    }
}

/// Generalized parallel model of type 2 (Fig. 2.4b): n ≥ 1 Maxwell branches
/// in parallel (n = 2: the two-layered Maxwell model).
#[derive(Debug, Clone, PartialEq)]
pub struct ParallelType2 {
    maxwell: Vec<Maxwell>,
}

impl ParallelType2 {
    /// Model from validated branches; errors if `maxwell` is empty.
    pub fn new(maxwell: Vec<Maxwell>) -> Result<Self, RheologyError> {
        if maxwell.is_empty() {
            return Err(RheologyError::Invalid(
                "ParallelType2: no Maxwell branch given; expected at least one".into(),
            ));
        }
        Ok(Self { maxwell })
    }
    /// Model from moduli (E_i Pa, c_i Pa·s), all finite and > 0, at least one branch.
    pub fn from_moduli(maxwell: &[(f64, f64)]) -> Result<Self, RheologyError> {
        Self::new(
            maxwell
                .iter()
                .map(|&(e, c)| Maxwell::new(e, c))
                .collect::<Result<_, _>>()?,
        )
    }
    /// The Maxwell branches.
    pub fn maxwell(&self) -> &[Maxwell] {
        &self.maxwell
    }
    /// Relaxation rates r_i = E_i/c_i (1/s).
    pub fn rates(&self) -> Vec<f64> {
        self.maxwell.iter().map(Maxwell::rate).collect()
    }
    /// Σ_{i=1}^{n} c_i (Pa·s) (Eq. 2.27 with the limit n).
    pub fn viscous_sum(&self) -> f64 {
        self.maxwell.iter().map(Maxwell::c).sum()
    }
    /// A_0..A_n (Eq. 2.5), ascending.
    pub fn a(&self) -> Vec<f64> {
        a_coefficients(&self.rates())
    }
    /// B^{p2} (Eq. 2.19) indexed by derivative order: length n+1, `v[0]` = 0,
    /// `v[j]` = B^{p2}_j for 1 ≤ j ≤ n.
    pub fn b_p2(&self) -> Vec<f64> {
        let r = self.rates();
        let table = b_coefficient_table(&r);
        let e: Vec<f64> = self.maxwell.iter().map(Maxwell::e).collect();
        (0..=r.len()).map(|j| weighted_b(&table, &e, j)).collect()
    }
    /// Constitutive law (Eq. 2.18): stress = A, strain = B^{p2}.
    pub fn law(&self) -> ConstitutiveLaw {
        ConstitutiveLaw {
            stress: self.a(),
            strain: self.b_p2(),
        }
    }
    /// Laplace-domain relaxation modulus G(s) = Σ_i E_i s/(s + r_i) (Pa).
    pub fn modulus(&self, s: Complex<f64>) -> Complex<f64> {
        self.maxwell
            .iter()
            .map(|m| s * m.e() / (s + m.rate()))
            .sum()
    }
}
