//! Serial ↔ parallel correspondence (thesis section 2.2, Table 2.1).
//!
//! Section 2.2 states that every serial model has a parallel model with the
//! same constitutive law. It is computed here from the partial fractions of
//! the compliance and the modulus, with x = −s > 0 on the negative real axis.
//!
//! **Serial → parallel.** The serial compliance is
//! J(s) = Σ_i 1/(c_i (s + r_i)) + 1/(c_{n+1} s) [+ 1/E_{n+1} for type 2].
//! The parallel modulus is G(s) = Σ_k E'_k s/(s + r'_k) [+ c' s] and must equal
//! 1/J(s). Let f(s) = s J(s) = Σ_i s/(c_i (s + r_i)) + 1/c_{n+1} [+ s/E_{n+1}];
//! then G(s)/s = 1/f(s). Since f'(s) = Σ_i r_i/(c_i (s + r_i)²) [+ 1/E_{n+1}] > 0,
//! f increases strictly between its poles −r_i and goes from −∞ to +∞ on each
//! interval (−r_{i+1}, −r_i); on (−r_1, 0) it rises from −∞ to f(0) = 1/c_{n+1} > 0;
//! for type 2 it rises from −∞ (s → −∞) to +∞ on (−∞, −r_n). Hence the zeros
//! −r'_k of f interlace with the poles,
//! 0 < r'_1 < r_1 < r'_2 < r_2 < … < r'_n < r_n [< r'_{n+1}],
//! and each is found by bisection on its own interval. The residues give
//! E'_k = 1/f'(−r'_k) > 0 and c'_k = E'_k/r'_k; for type 1 the parallel dashpot
//! is c' = lim_{s→∞} G(s)/s = 1/(Σ_i 1/c_i + 1/c_{n+1}).
//! Type 1 (n Kelvin + dashpot) ↦ parallel type 1 with n branches + dashpot;
//! type 2 (n Kelvin + Maxwell) ↦ parallel type 2 with n + 1 branches.
//!
//! **Parallel → serial.** With g(s) = G(s)/s = Σ_k E'_k/(s + r'_k) [+ c'],
//! J(s) = 1/(s g(s)). The pole s = 0 has residue 1/g(0), so the serial dashpot
//! is c_{n+1} = Σ_k c'_k [+ c'] (the sum of Eq. 2.27); the other poles are the
//! zeros −r_i of g (g' < 0: one in each (−r'_{k+1}, −r'_k), and for type 1 one
//! more in (−∞, −r'_n)), with c_i = r_i Σ_k E'_k/(r'_k − r_i)² and E_i = r_i c_i.
//! For type 2, J(∞) = 1/Σ_k E'_k gives E_{n+1} = Σ_k E'_k.
//!
//! Elements with equal rates (relative difference ≤ 1e−9) are merged first
//! (two Kelvin elements of equal rate act as one with 1/c = 1/c_a + 1/c_b;
//! two Maxwell branches of equal rate as one with E = E_a + E_b,
//! c = c_a + c_b), so the result may have fewer elements than the input.

use super::elements::{Kelvin, Maxwell, Viscous};
use super::generalized::{ParallelType1, ParallelType2, SerialType1, SerialType2};
use super::RheologyError;

/// Relative tolerance below which two rates count as equal and are merged.
pub const MERGE_REL_TOL: f64 = 1e-9;

/// Sort (rate, weight) pairs by rate and merge equal rates (weights add, rate
/// is the weight-averaged one).
fn merge_poles(mut poles: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    poles.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(poles.len());
    for (r, w) in poles {
        match out.last_mut() {
            Some(last) if (r - last.0).abs() <= MERGE_REL_TOL * r.abs().max(last.0.abs()) => {
                let wsum = last.1 + w;
                last.0 = (last.0 * last.1 + r * w) / wsum;
                last.1 = wsum;
            }
            _ => out.push((r, w)),
        }
    }
    out
}

/// Root of `f` in (lo, hi) where f > 0 just right of lo and f < 0 just left
/// of hi (f strictly decreasing), by bisection to machine precision.
fn bisect(f: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> Result<f64, RheologyError> {
    for _ in 0..4000 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let v = f(mid);
        if v.is_nan() {
            return Err(RheologyError::Conversion(format!(
                "root function is NaN at x = {mid:e} while bisecting ({lo:e}, {hi:e})"
            )));
        }
        if v > 0.0 {
            lo = mid;
        } else if v < 0.0 {
            hi = mid;
        } else {
            return Ok(mid);
        }
    }
    Ok(0.5 * (lo + hi))
}

/// Bracket the root of a decreasing `f` on (lo, ∞) (f > 0 just right of lo,
/// f < 0 for large x) by doubling; returns (a, b) with f(a+) > 0 ≥ f(b).
fn bracket_above(f: &dyn Fn(f64) -> f64, lo: f64) -> Result<(f64, f64), RheologyError> {
    let mut a = lo;
    let mut b = if lo > 0.0 { 2.0 * lo } else { 1.0 };
    for _ in 0..2100 {
        let v = f(b);
        if v.is_nan() {
            break;
        }
        if v <= 0.0 {
            return Ok((a, b));
        }
        a = b;
        b *= 2.0;
        if !b.is_finite() {
            break;
        }
    }
    Err(RheologyError::Conversion(format!(
        "could not bracket the largest root above x = {lo:e}"
    )))
}

/// Roots of a function decreasing from +∞ (or a positive value) to −∞ on
/// each interval between consecutive `bounds`, plus one on (last bound, ∞)
/// if `unbounded_last`.
fn interlaced_roots(
    f: &dyn Fn(f64) -> f64,
    bounds: &[f64],
    unbounded_last: bool,
) -> Result<Vec<f64>, RheologyError> {
    let mut roots = Vec::with_capacity(bounds.len());
    for w in bounds.windows(2) {
        roots.push(bisect(f, w[0], w[1])?);
    }
    if unbounded_last {
        let last = bounds.last().copied().unwrap_or(0.0);
        let (a, b) = bracket_above(f, last)?;
        roots.push(bisect(f, a, b)?);
    }
    Ok(roots)
}

fn conversion_error(what: &str, e: RheologyError) -> RheologyError {
    RheologyError::Conversion(format!("{what}: {e}"))
}

/// Partial fractions of 1/f(s), f(s) = s J(s) of a serial model with merged
/// Kelvin poles (rate r_i, weight w_i = 1/c_i), dashpot c0 and optional
/// spring E0. Returns the parallel branches (E'_k, c'_k), sorted by rate.
fn serial_to_branches(
    poles: &[(f64, f64)],
    c0: f64,
    e0: Option<f64>,
) -> Result<Vec<Maxwell>, RheologyError> {
    let inv_e0 = e0.map_or(0.0, |e| 1.0 / e);
    // F(x) = f(−x) = 1/c0 − x Σ w_i/(r_i − x) − x/E0, decreasing between poles.
    let f =
        |x: f64| 1.0 / c0 - x * poles.iter().map(|&(r, w)| w / (r - x)).sum::<f64>() - x * inv_e0;
    let mut bounds = vec![0.0];
    bounds.extend(poles.iter().map(|p| p.0));
    let roots = interlaced_roots(&f, &bounds, e0.is_some())?;
    roots
        .iter()
        .map(|&x| {
            // f'(−x) = Σ w_i r_i/(r_i − x)² + 1/E0; residue of 1/f is 1/f'.
            let d: f64 = poles
                .iter()
                .map(|&(r, w)| w * r / ((r - x) * (r - x)))
                .sum::<f64>()
                + inv_e0;
            let e = 1.0 / d;
            Maxwell::new(e, e / x).map_err(|err| conversion_error("parallel branch", err))
        })
        .collect()
}

/// Kelvin elements from the zeros of g(s) = Σ_k E'_k/(s + r'_k) + c' for
/// merged branch poles (rate r'_k, weight E'_k), sorted by rate.
fn branches_to_kelvin(
    poles: &[(f64, f64)],
    c_par: Option<f64>,
) -> Result<Vec<Kelvin>, RheologyError> {
    let c_par_v = c_par.unwrap_or(0.0);
    // H(x) = −g(−x) = −c' − Σ E'_k/(r'_k − x): decreasing between poles.
    let h = |x: f64| -c_par_v - poles.iter().map(|&(r, e)| e / (r - x)).sum::<f64>();
    let bounds: Vec<f64> = poles.iter().map(|p| p.0).collect();
    // The root on (r'_n, ∞) exists only for type 1 with at least one branch
    // (with no branch, G(s) = c' s is already a dashpot: no Kelvin element).
    let roots = interlaced_roots(&h, &bounds, c_par.is_some() && !poles.is_empty())?;
    roots
        .iter()
        .map(|&x| {
            let c = x * poles
                .iter()
                .map(|&(r, e)| e / ((r - x) * (r - x)))
                .sum::<f64>();
            Kelvin::new(x * c, c).map_err(|err| conversion_error("serial Kelvin element", err))
        })
        .collect()
}

impl SerialType1 {
    /// The parallel model of type 1 with the same constitutive law (n Maxwell
    /// branches + dashpot; fewer branches if Kelvin rates coincide). See the
    /// module documentation for the method.
    pub fn to_parallel(&self) -> Result<ParallelType1, RheologyError> {
        let poles = merge_poles(
            self.kelvin()
                .iter()
                .map(|k| (k.rate(), 1.0 / k.c()))
                .collect(),
        );
        let c0 = self.dashpot().c();
        let branches = serial_to_branches(&poles, c0, None)?;
        let c_par = 1.0 / (poles.iter().map(|p| p.1).sum::<f64>() + 1.0 / c0);
        let dashpot = Viscous::new(c_par).map_err(|e| conversion_error("parallel dashpot", e))?;
        Ok(ParallelType1::new(branches, dashpot))
    }
}

impl SerialType2 {
    /// The parallel model of type 2 with the same constitutive law (n + 1
    /// Maxwell branches; fewer if Kelvin rates coincide).
    pub fn to_parallel(&self) -> Result<ParallelType2, RheologyError> {
        let poles = merge_poles(
            self.kelvin()
                .iter()
                .map(|k| (k.rate(), 1.0 / k.c()))
                .collect(),
        );
        let m = self.maxwell();
        let branches = serial_to_branches(&poles, m.c(), Some(m.e()))?;
        ParallelType2::new(branches)
    }
}

impl ParallelType1 {
    /// The serial model of type 1 with the same constitutive law: n Kelvin
    /// elements (fewer if branch rates coincide) and the dashpot
    /// c_{n+1} = Σ_{i=1}^{n+1} c_i.
    pub fn to_serial(&self) -> Result<SerialType1, RheologyError> {
        let poles = merge_poles(self.maxwell().iter().map(|m| (m.rate(), m.e())).collect());
        let kelvin = branches_to_kelvin(&poles, Some(self.dashpot().c()))?;
        let dashpot =
            Viscous::new(self.viscous_sum()).map_err(|e| conversion_error("serial dashpot", e))?;
        Ok(SerialType1::new(kelvin, dashpot))
    }
}

impl ParallelType2 {
    /// The serial model of type 2 with the same constitutive law: n − 1 Kelvin
    /// elements (fewer if branch rates coincide) and a Maxwell element with
    /// E_{n+1} = Σ E_i, c_{n+1} = Σ c_i.
    pub fn to_serial(&self) -> Result<SerialType2, RheologyError> {
        let poles = merge_poles(self.maxwell().iter().map(|m| (m.rate(), m.e())).collect());
        let kelvin = branches_to_kelvin(&poles, None)?;
        let e_sum: f64 = self.maxwell().iter().map(Maxwell::e).sum();
        let maxwell = Maxwell::new(e_sum, self.viscous_sum())
            .map_err(|e| conversion_error("serial Maxwell element", e))?;
        Ok(SerialType2::new(kelvin, maxwell))
    }
}
