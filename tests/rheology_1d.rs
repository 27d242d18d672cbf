//! Tests of the 1D physically-based models (thesis chapter 2) against
//! independent computations: brute-force symmetric sums, RK4 integration of
//! the element networks written here, steady sinusoidal responses, and
//! invariants of the serial/parallel correspondence.

use nalgebra::Complex;
use rheograsp::rheology::*;

// ---------------------------------------------------------------- helpers

/// One classical RK4 step of y' = f(y) (autonomous).
fn rk4(f: &dyn Fn(&[f64]) -> Vec<f64>, y: &[f64], h: f64) -> Vec<f64> {
    let add = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> {
        a.iter().zip(b).map(|(x, y)| x + s * y).collect()
    };
    let k1 = f(y);
    let k2 = f(&add(y, &k1, 0.5 * h));
    let k3 = f(&add(y, &k2, 0.5 * h));
    let k4 = f(&add(y, &k3, h));
    (0..y.len())
        .map(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
        .collect()
}

/// One RK4 step of a non-autonomous y' = f(t, y).
fn rk4_t(f: &dyn Fn(f64, &[f64]) -> Vec<f64>, t: f64, y: &[f64], h: f64) -> Vec<f64> {
    let add = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> {
        a.iter().zip(b).map(|(x, y)| x + s * y).collect()
    };
    let k1 = f(t, y);
    let k2 = f(t + 0.5 * h, &add(y, &k1, 0.5 * h));
    let k3 = f(t + 0.5 * h, &add(y, &k2, 0.5 * h));
    let k4 = f(t + h, &add(y, &k3, h));
    (0..y.len())
        .map(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

fn crel(a: Complex<f64>, b: Complex<f64>) -> f64 {
    (a - b).norm() / a.norm().max(b.norm())
}

/// Elementary symmetric polynomial e_k of `r`, by brute force over subsets.
fn elem_sym(r: &[f64], k: usize) -> f64 {
    let n = r.len();
    (0u32..(1 << n))
        .filter(|m| m.count_ones() as usize == k)
        .map(|m| {
            (0..n)
                .filter(|i| m >> i & 1 == 1)
                .map(|i| r[i])
                .product::<f64>()
        })
        .sum()
}

const KELVIN3: [(f64, f64); 3] = [(1.0, 5.0), (6.0, 4.0), (21.0, 3.0)];
const MAXWELL3: [(f64, f64); 3] = [(2.0, 10.0), (3.0, 2.0), (14.0, 2.0)];

// ------------------------------------------------------ coefficient formulas

#[test]
fn a_coefficients_are_elementary_symmetric_polynomials() {
    let r = [0.3, 1.7, 2.2, 5.0, 0.01];
    let a = a_coefficients(&r);
    let n = r.len();
    assert_eq!(a.len(), n + 1);
    for k in 0..=n {
        // A_{n-k} = e_k (Eq. 2.6, as unordered products)
        assert!(rel(a[n - k], elem_sym(&r, k)) < 1e-13, "A_{}", n - k);
    }
    // Eq. 2.5 as a polynomial identity at a few points
    for s in [-0.7, 0.0, 0.4, 3.3] {
        let prod: f64 = r.iter().map(|ri| s + ri).product();
        let poly: f64 = a
            .iter()
            .enumerate()
            .map(|(i, ai)| ai * f64::powi(s, i as i32))
            .sum();
        assert!((prod - poly).abs() <= 1e-12 * prod.abs().max(1.0));
    }
    assert_eq!(a_coefficients(&[]), vec![1.0]);
}

#[test]
fn b_table_matches_products_without_i() {
    let r = [0.3, 1.7, 2.2, 5.0];
    let table = b_coefficient_table(&r);
    let n = r.len();
    for (i, row) in table.iter().enumerate() {
        let others: Vec<f64> = (0..n).filter(|&j| j != i).map(|j| r[j]).collect();
        assert_eq!(row.len(), n);
        for (k, b) in row.iter().enumerate() {
            // B_{i,k} = e_k(r without r_i) (Eq. 2.9)
            assert!(rel(*b, elem_sym(&others, k)) < 1e-13, "B_{i},{k}");
        }
    }
}

#[test]
fn basic_element_laws() {
    let (e, c) = (3.0, 0.7);
    for s in [
        Complex::new(0.3, 0.0),
        Complex::new(-0.2, 1.9),
        Complex::new(4.0, -2.0),
    ] {
        assert!(
            crel(
                Elastic::new(e).unwrap().law().transfer(s),
                Complex::new(e, 0.0)
            ) < 1e-15
        );
        assert!(crel(Viscous::new(c).unwrap().law().transfer(s), s * c) < 1e-15);
        assert!(crel(Kelvin::new(e, c).unwrap().law().transfer(s), s * c + e) < 1e-15);
        // Maxwell: compliance 1/E + 1/(c s)
        let g = 1.0 / (1.0 / e + 1.0 / (s * c));
        assert!(crel(Maxwell::new(e, c).unwrap().law().transfer(s), g) < 1e-14);
    }
    // exact Maxwell step vs RK4 of σ' = E ε' − (E/c) σ
    let m = Maxwell::new(e, c).unwrap();
    let f = |y: &[f64]| vec![e * 0.3 - e / c * y[0]];
    let mut y = vec![1.5];
    for _ in 0..1000 {
        y = rk4(&f, &y, 1e-3);
    }
    assert!(rel(m.step(1.5, 0.3, 1.0), y[0]) < 1e-10);
}

/// Steady sinusoidal response measured from an RK4 run: returns the complex
/// amplitude a + i b of y ≈ a sin(ωt) + b cos(ωt), measured over whole
/// periods after a settling time.
fn steady_amplitude(
    omega: f64,
    n_state: usize,
    rhs: &dyn Fn(f64, &[f64]) -> Vec<f64>,
    output: &dyn Fn(f64, &[f64]) -> f64,
) -> Complex<f64> {
    let period = 2.0 * std::f64::consts::PI / omega;
    let per = (period / 0.004).ceil() as usize;
    let h = period / per as f64;
    let settle_periods = (160.0 / period).ceil() as usize;
    let measure_periods = 2;
    let mut y = vec![0.0; n_state];
    let mut t = 0.0;
    for _ in 0..settle_periods * per {
        y = rk4_t(rhs, t, &y, h);
        t += h;
    }
    let (mut a, mut b) = (0.0, 0.0);
    // trapezoid on a periodic integrand = plain sum over one sample per step
    for _ in 0..measure_periods * per {
        let v = output(t, &y);
        a += v * (omega * t).sin();
        b += v * (omega * t).cos();
        y = rk4_t(rhs, t, &y, h);
        t += h;
    }
    let scale = 2.0 / (measure_periods * per) as f64;
    Complex::new(a * scale, b * scale)
}

/// Network of a parallel model driven by ε = sin ωt; output σ.
fn parallel_sine_modulus(branches: &[(f64, f64)], c_dash: f64, omega: f64) -> Complex<f64> {
    let br = branches.to_vec();
    let rhs = move |t: f64, y: &[f64]| -> Vec<f64> {
        let rate = omega * (omega * t).cos();
        br.iter()
            .zip(y)
            .map(|(&(e, c), s)| e * rate - e / c * s)
            .collect()
    };
    let out = move |t: f64, y: &[f64]| y.iter().sum::<f64>() + c_dash * omega * (omega * t).cos();
    steady_amplitude(omega, branches.len(), &rhs, &out)
}

/// Network of a serial model driven by σ = sin ωt; output ε. Returns the
/// measured modulus 1/J.
fn serial_sine_modulus(
    kelvin: &[(f64, f64)],
    c_last: f64,
    e_last: Option<f64>,
    omega: f64,
) -> Complex<f64> {
    let kv = kelvin.to_vec();
    let n = kv.len();
    // state: Kelvin strains ε_i, dashpot strain ε_d
    let rhs = move |t: f64, y: &[f64]| -> Vec<f64> {
        let sigma = (omega * t).sin();
        let mut d: Vec<f64> = kv
            .iter()
            .zip(y)
            .map(|(&(e, c), x)| (sigma - e * x) / c)
            .collect();
        d.push(sigma / c_last);
        d
    };
    let out = move |t: f64, y: &[f64]| {
        y.iter().sum::<f64>() + e_last.map_or(0.0, |e| (omega * t).sin() / e)
    };
    1.0 / steady_amplitude(omega, n + 1, &rhs, &out)
}

#[test]
fn laws_match_sinusoidal_response_of_networks() {
    let p1 = ParallelType1::from_moduli(&MAXWELL3, 0.5).unwrap();
    let p2 = ParallelType2::from_moduli(&MAXWELL3).unwrap();
    let s1 = SerialType1::from_moduli(&KELVIN3, 2.5).unwrap();
    let s2 = SerialType2::from_moduli(&KELVIN3, 8.0, 2.5).unwrap();
    for omega in [0.3, 1.1, 4.0] {
        let s = Complex::new(0.0, omega);
        let cases = [
            (
                "parallel 1",
                p1.law().transfer(s),
                parallel_sine_modulus(&MAXWELL3, 0.5, omega),
            ),
            (
                "parallel 2",
                p2.law().transfer(s),
                parallel_sine_modulus(&MAXWELL3, 0.0, omega),
            ),
            (
                "serial 1",
                s1.law().transfer(s),
                serial_sine_modulus(&KELVIN3, 2.5, None, omega),
            ),
            (
                "serial 2",
                s2.law().transfer(s),
                serial_sine_modulus(&KELVIN3, 2.5, Some(8.0), omega),
            ),
        ];
        for (name, law, measured) in cases {
            assert!(
                crel(law, measured) < 1e-6,
                "{name} at ω = {omega}: law {law} vs network {measured}"
            );
        }
    }
}

#[test]
fn law_orders_follow_table_2_1() {
    let n = 3;
    let s1 = SerialType1::from_moduli(&KELVIN3, 2.5).unwrap().law();
    let s2 = SerialType2::from_moduli(&KELVIN3, 8.0, 2.5).unwrap().law();
    let p1 = ParallelType1::from_moduli(&MAXWELL3, 0.5).unwrap().law();
    let p2 = ParallelType2::from_moduli(&MAXWELL3).unwrap().law();
    assert_eq!(s1.orders(), (Some(n), Some(n + 1)));
    assert_eq!(s2.orders(), (Some(n + 1), Some(n + 1)));
    assert_eq!(p1.orders(), (Some(n), Some(n + 1)));
    assert_eq!(p2.orders(), (Some(n), Some(n)));
    for law in [&s1, &s2, &p1, &p2] {
        assert_eq!(law.strain[0], 0.0, "no constant strain term");
    }
}

#[test]
fn laws_match_laplace_domain_compliance_and_modulus_formulas() {
    // Transfer functions from the coefficients vs the parameter formulas
    // written out here (Eq. 2.4 and the parallel sum).
    let s1 = SerialType1::from_moduli(&KELVIN3, 2.5).unwrap();
    let s2 = SerialType2::from_moduli(&KELVIN3, 8.0, 2.5).unwrap();
    let p1 = ParallelType1::from_moduli(&MAXWELL3, 0.5).unwrap();
    let p2 = ParallelType2::from_moduli(&MAXWELL3).unwrap();
    for s in [
        Complex::new(0.05, 0.0),
        Complex::new(-0.1, 2.0),
        Complex::new(3.0, 30.0),
        Complex::new(-40.0, 1.0),
    ] {
        let j1: Complex<f64> = KELVIN3
            .iter()
            .map(|&(e, c)| 1.0 / (s * c + e))
            .sum::<Complex<f64>>()
            + 1.0 / (s * 2.5);
        let j2 = j1 + 1.0 / 8.0;
        let g: Complex<f64> = MAXWELL3
            .iter()
            .map(|&(e, c)| 1.0 / (1.0 / e + 1.0 / (s * c)))
            .sum();
        assert!(crel(s1.law().transfer(s), 1.0 / j1) < 1e-12);
        assert!(crel(s2.law().transfer(s), 1.0 / j2) < 1e-12);
        assert!(crel(p1.law().transfer(s), g + s * 0.5) < 1e-12);
        assert!(crel(p2.law().transfer(s), g) < 1e-12);
        assert!(crel(s1.compliance(s), j1) < 1e-13);
        assert!(crel(p1.modulus(s), g + s * 0.5) < 1e-13);
    }
}

#[test]
fn normalized_comparison_is_scale_free_and_discriminating() {
    let law = ParallelType1::from_moduli(&MAXWELL3, 0.5).unwrap().law();
    let scaled = ConstitutiveLaw {
        stress: law.stress.iter().map(|x| -3.7 * x).collect(),
        strain: law.strain.iter().map(|x| -3.7 * x).collect(),
    };
    assert!(law.equivalent(&scaled, 1e-14));
    let n = law.normalized().unwrap();
    assert_eq!(*n.stress.last().unwrap(), 1.0);
    let mut perturbed = law.clone();
    perturbed.strain[2] *= 1.0 + 1e-6;
    assert!(!law.equivalent(&perturbed, 1e-9));
    assert!(law.equivalent(&perturbed, 1e-5));
    let other = ParallelType2::from_moduli(&MAXWELL3).unwrap().law();
    assert!(!law.equivalent(&other, 1e-3));
    // residual of the law for σ = H(λ) e^{λt}, ε = e^{λt} at t = 0
    let lambda = 0.8;
    let h = law.transfer_real(lambda);
    let sig: Vec<f64> = (0..5).map(|k| h * lambda.powi(k)).collect();
    let eps: Vec<f64> = (0..5).map(|k| lambda.powi(k)).collect();
    assert!(
        law.residual(&sig, &eps).abs() < 1e-12 * law.strain.iter().map(|x| x.abs()).sum::<f64>()
    );
}

// ------------------------------------------------ serial <-> parallel

fn serial1_cases() -> Vec<(Vec<(f64, f64)>, f64)> {
    vec![
        (vec![], 3.0),
        (vec![(2.0, 1.0)], 0.4),
        (KELVIN3.to_vec(), 2.5),
        (vec![(1e4, 1e7), (3e4, 5e5), (2e3, 10.0), (5.0, 0.2)], 100.0),
        // clay-scale moduli, widely spread rates
        (vec![(3.17e4, 7.46e6), (6.47e4, 4.0e5)], 100.0),
    ]
}

fn check_same_law(a: &ConstitutiveLaw, b: &ConstitutiveLaw, what: &str) {
    assert!(
        a.equivalent(b, 1e-8),
        "{what}: coefficients differ\n{a:?}\n{b:?}"
    );
    for s in [
        Complex::new(1e-4, 0.0),
        Complex::new(0.3, 0.0),
        Complex::new(17.0, 0.0),
        Complex::new(0.0, 0.01),
        Complex::new(0.0, 1.0),
        Complex::new(-0.05, 3.0),
        Complex::new(2.0, -50.0),
        Complex::new(0.0, 1e3),
    ] {
        assert!(
            crel(a.transfer(s), b.transfer(s)) < 1e-9,
            "{what}: H({s}) differs"
        );
    }
}

#[test]
fn serial_type1_to_parallel_type1() {
    for (kelvin, c0) in serial1_cases() {
        let serial = SerialType1::from_moduli(&kelvin, c0).unwrap();
        let par = serial.to_parallel().unwrap();
        assert_eq!(par.maxwell().len(), kelvin.len());
        check_same_law(&serial.law(), &par.law(), "serial 1 -> parallel 1");
        // interlacing 0 < r'_1 < r_1 < r'_2 < r_2 < ...
        let mut r = serial.rates();
        r.sort_by(f64::total_cmp);
        let mut rp = par.rates();
        rp.sort_by(f64::total_cmp);
        let mut lower = 0.0;
        for (rpi, ri) in rp.iter().zip(&r) {
            assert!(
                lower < *rpi && rpi < ri,
                "interlacing violated: {rp:?} vs {r:?}"
            );
            lower = *ri;
        }
        // high-frequency limit: all dashpots in series
        let series = 1.0 / (kelvin.iter().map(|k| 1.0 / k.1).sum::<f64>() + 1.0 / c0);
        assert!(rel(par.dashpot().c(), series) < 1e-12);
        // low-frequency limit: serial dashpot = Σ parallel dashpots (Eq. 2.27 sum)
        assert!(rel(par.viscous_sum(), c0) < 1e-9);
        // round trip
        let back = par.to_serial().unwrap();
        let mut orig = kelvin.clone();
        orig.sort_by(|a, b| (a.0 / a.1).total_cmp(&(b.0 / b.1)));
        for (k, (e, c)) in back.kelvin().iter().zip(&orig) {
            assert!(
                rel(k.e(), *e) < 1e-8 && rel(k.c(), *c) < 1e-8,
                "round trip {k:?} vs {e},{c}"
            );
        }
        assert!(rel(back.dashpot().c(), c0) < 1e-9);
    }
}

#[test]
fn serial_type2_to_parallel_type2() {
    for (kelvin, c0) in serial1_cases() {
        let e0 = 7.5e3;
        let serial = SerialType2::from_moduli(&kelvin, e0, c0).unwrap();
        let par = serial.to_parallel().unwrap();
        assert_eq!(par.maxwell().len(), kelvin.len() + 1);
        check_same_law(&serial.law(), &par.law(), "serial 2 -> parallel 2");
        let mut r = serial.rates();
        r.sort_by(f64::total_cmp);
        let mut rp = par.rates();
        rp.sort_by(f64::total_cmp);
        for (k, ri) in r.iter().enumerate() {
            assert!(
                rp[k] < *ri && *ri < rp[k + 1],
                "interlacing violated: {rp:?} vs {r:?}"
            );
        }
        // instantaneous modulus and total viscosity
        let e_sum: f64 = par.maxwell().iter().map(|m| m.e()).sum();
        assert!(rel(e_sum, e0) < 1e-9);
        assert!(rel(par.viscous_sum(), c0) < 1e-9);
        let back = par.to_serial().unwrap();
        assert!(rel(back.maxwell().e(), e0) < 1e-9 && rel(back.maxwell().c(), c0) < 1e-9);
        check_same_law(&back.law(), &serial.law(), "round trip serial 2");
    }
}

#[test]
fn five_element_to_serial_and_back() {
    // Table 6.10, red-06 (c3 = 100 Pa·s)
    let par =
        ParallelType1::from_moduli(&[(2.8650e4, 8.8323e6), (6.0364e4, 5.4820e5)], 100.0).unwrap();
    let serial = par.to_serial().unwrap();
    assert_eq!(serial.kelvin().len(), 2);
    check_same_law(&par.law(), &serial.law(), "five-element -> serial 1");
    assert!(rel(serial.dashpot().c(), 8.8323e6 + 5.4820e5 + 100.0) < 1e-12);
    let again = serial.to_parallel().unwrap();
    let mut orig: Vec<_> = par.maxwell().to_vec();
    orig.sort_by(|a, b| a.rate().total_cmp(&b.rate()));
    for (a, b) in again.maxwell().iter().zip(&orig) {
        assert!(rel(a.e(), b.e()) < 1e-8 && rel(a.c(), b.c()) < 1e-8);
    }
    // two-layered Maxwell model -> serial type 2 with one Kelvin element
    let p2 = ParallelType2::from_moduli(&[(2.0, 10.0), (3.0, 2.0)]).unwrap();
    let s2 = p2.to_serial().unwrap();
    assert_eq!(s2.kelvin().len(), 1);
    check_same_law(&p2.law(), &s2.law(), "two-layer Maxwell -> serial 2");
}

#[test]
fn equal_rates_are_merged() {
    // two Kelvin elements with the same rate act as one
    let serial = SerialType1::from_moduli(&[(2.0, 4.0), (1.0, 2.0), (9.0, 1.0)], 1.5).unwrap();
    let par = serial.to_parallel().unwrap();
    assert_eq!(par.maxwell().len(), 2);
    check_same_law(&serial.law().normalized().unwrap(), &serial.law(), "self");
    for s in [
        Complex::new(0.2, 0.0),
        Complex::new(0.0, 2.0),
        Complex::new(5.0, 5.0),
    ] {
        assert!(crel(serial.law().transfer(s), par.law().transfer(s)) < 1e-10);
    }
}

/// RK4 stress response of a serial model to a piecewise-linear strain
/// history (left limits at the knots), h = `h`, knots multiples of h.
fn serial_strain_driven(
    kelvin: &[(f64, f64)],
    c0: f64,
    e0: Option<f64>,
    times: &[f64],
    strains: &[f64],
    h: f64,
) -> Vec<f64> {
    let n = kelvin.len();
    let inv_c: f64 = kelvin.iter().map(|k| 1.0 / k.1).sum();
    let sigma_type1 = |y: &[f64], rate: f64| {
        c0 * (rate
            + kelvin
                .iter()
                .zip(y)
                .map(|(k, x)| k.0 / k.1 * x)
                .sum::<f64>())
            / (1.0 + c0 * inv_c)
    };
    let mut y = vec![0.0; if e0.is_some() { n + 1 } else { n }];
    let mut out = vec![0.0];
    let rate0 = (strains[1] - strains[0]) / (times[1] - times[0]);
    if e0.is_none() {
        out[0] = sigma_type1(&y, rate0);
    }
    for k in 1..times.len() {
        let rate = (strains[k] - strains[k - 1]) / (times[k] - times[k - 1]);
        let steps = ((times[k] - times[k - 1]) / h).round() as usize;
        let f = |y: &[f64]| -> Vec<f64> {
            match e0 {
                None => {
                    let s = sigma_type1(y, rate);
                    kelvin
                        .iter()
                        .zip(y)
                        .map(|(&(e, c), x)| (s - e * x) / c)
                        .collect()
                }
                Some(e0) => {
                    let s = y[n];
                    let mut d: Vec<f64> = kelvin
                        .iter()
                        .zip(y)
                        .map(|(&(e, c), x)| (s - e * x) / c)
                        .collect();
                    let kel_rate: f64 = d.iter().sum();
                    d.push(e0 * (rate - s / c0 - kel_rate));
                    d
                }
            }
        };
        for _ in 0..steps {
            y = rk4(&f, &y, h);
        }
        out.push(match e0 {
            None => sigma_type1(&y, rate),
            Some(_) => y[n],
        });
    }
    out
}

#[test]
fn serial_and_parallel_agree_in_time_simulation() {
    let times = [0.0, 1.0, 2.0, 3.0, 5.0, 6.0, 8.0, 10.0, 14.0];
    let strains = [0.0, 0.01, 0.015, 0.015, 0.005, 0.012, 0.012, 0.0, 0.0];
    let hist = StrainHistory::new(times.to_vec(), strains.to_vec()).unwrap();
    let h = 1e-3;
    // type 1
    let s1 = SerialType1::from_moduli(&KELVIN3, 2.5).unwrap();
    let p1 = s1.to_parallel().unwrap();
    let rk = serial_strain_driven(&KELVIN3, 2.5, None, &times, &strains, h);
    let exact = p1.stress_response(&hist);
    let scale = rk.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (k, (a, b)) in rk.iter().zip(&exact).enumerate() {
        assert!(
            (a - b).abs() < 1e-8 * scale,
            "type 1 knot {k}: serial {a} vs parallel {b}"
        );
    }
    // type 2
    let s2 = SerialType2::from_moduli(&KELVIN3, 8.0, 2.5).unwrap();
    let p2 = s2.to_parallel().unwrap();
    let rk = serial_strain_driven(&KELVIN3, 2.5, Some(8.0), &times, &strains, h);
    let exact = p2.stress_response(&hist);
    let scale = rk.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (k, (a, b)) in rk.iter().zip(&exact).enumerate() {
        assert!(
            (a - b).abs() < 1e-8 * scale,
            "type 2 knot {k}: serial {a} vs parallel {b}"
        );
    }
}

// --------------------------------------------------------- closed forms

/// RK4 of a parallel network under push (rate p, t_p) / hold: returns
/// (times, stresses) sampled every step plus final state and ∫σ.
struct PushHoldRun {
    t: Vec<f64>,
    sigma: Vec<f64>,
    branch_at_release: Vec<f64>,
    integral: f64,
}

fn rk4_push_hold(
    branches: &[(f64, f64)],
    c0: f64,
    p: f64,
    t_p: f64,
    t_h: f64,
    h: f64,
) -> PushHoldRun {
    let n = branches.len();
    // state: σ_i, ∫σ
    let mut y = vec![0.0; n + 1];
    let mut run = PushHoldRun {
        t: vec![0.0],
        sigma: vec![c0 * p],
        branch_at_release: vec![],
        integral: 0.0,
    };
    for (rate, dur) in [(p, t_p), (0.0, t_h)] {
        let f = |y: &[f64]| -> Vec<f64> {
            let mut d: Vec<f64> = branches
                .iter()
                .zip(y)
                .map(|(&(e, c), s)| e * rate - e / c * s)
                .collect();
            d.push(y[..n].iter().sum::<f64>() + c0 * rate);
            d
        };
        let steps = (dur / h).round() as usize;
        let t0 = *run.t.last().unwrap();
        for k in 1..=steps {
            y = rk4(&f, &y, h);
            run.t.push(t0 + k as f64 * h);
            run.sigma.push(y[..n].iter().sum::<f64>() + c0 * rate);
        }
    }
    run.branch_at_release = y[..n].to_vec();
    run.integral = y[n];
    run
}

/// RK4 of stress-free recovery of a parallel type 1 model: ε' = −Σσ_i/c0.
fn rk4_recover_type1(
    branches: &[(f64, f64)],
    c0: f64,
    eps: f64,
    sigma: &[f64],
    t: f64,
    h: f64,
) -> (f64, Vec<f64>) {
    let n = branches.len();
    let f = |y: &[f64]| -> Vec<f64> {
        let rate = -y[..n].iter().sum::<f64>() / c0;
        let mut d: Vec<f64> = branches
            .iter()
            .zip(y)
            .map(|(&(e, c), s)| e * rate - e / c * s)
            .collect();
        d.push(rate);
        d
    };
    let mut y = sigma.to_vec();
    y.push(eps);
    for _ in 0..(t / h).round() as usize {
        y = rk4(&f, &y, h);
    }
    (y[n], y[..n].to_vec())
}

#[test]
fn parallel_type1_closed_forms_match_integration() {
    let (p, t_p, t_h) = (0.004, 3.0, 12.0);
    let model = ParallelType1::from_moduli(&MAXWELL3, 0.5).unwrap();
    let run = rk4_push_hold(&MAXWELL3, 0.5, p, t_p, t_h, 1e-3);
    let peak = run.sigma.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (&t, &s) in run.t.iter().zip(&run.sigma).step_by(97) {
        assert!(
            (model.push_hold_stress(p, t_p, t) - s).abs() < 1e-9 * peak,
            "t = {t}"
        );
    }
    // explicit phase formulas and the drop c_{n+1} p at t_p
    let before = model.push_stress(p, t_p);
    let after = model.hold_stress(p, t_p, t_p);
    assert!(rel(before - after, 0.5 * p) < 1e-12);
    assert!(rel(model.push_hold_stress(p, t_p, t_p), before) < 1e-15);
    assert!(rel(model.push_hold_stress(p, t_p, t_p + 1e-12), after) < 1e-9);
    assert_eq!(model.push_hold_stress(p, t_p, -1.0), 0.0);
    // Eq. 2.20 at t = 0: only the dashpot carries stress
    assert!(rel(model.push_stress(p, 0.0), 0.5 * p) < 1e-15);
    // stress integral
    let integral = model.stress_integral(p, t_p, t_h).unwrap();
    assert!(
        rel(integral, run.integral) < 1e-9,
        "{integral} vs {}",
        run.integral
    );
    // residual strain (2.27) vs RK4 recovery from the integrated release state
    let eps_inf = model.residual_strain(p, t_p, t_h).unwrap();
    let (eps_rk, sig_rk) =
        rk4_recover_type1(&MAXWELL3, 0.5, p * t_p, &run.branch_at_release, 200.0, 2e-3);
    assert!(
        sig_rk.iter().all(|s| s.abs() < 1e-12),
        "not recovered: {sig_rk:?}"
    );
    assert!(rel(eps_inf, eps_rk) < 1e-8, "{eps_inf} vs {eps_rk}");
    assert!(eps_inf > 0.0 && eps_inf < p * t_p);
    // exact recovery at intermediate times vs RK4
    let state = model.push_hold_state(p, t_p, t_p + t_h);
    for t in [0.3, 2.0, 9.0] {
        let exact = model.recover(&state, t).unwrap();
        let (e_rk, s_rk) =
            rk4_recover_type1(&MAXWELL3, 0.5, p * t_p, &run.branch_at_release, t, 1e-3);
        assert!(rel(exact.strain, e_rk) < 1e-9, "recover({t}) strain");
        for (a, b) in exact.branch_stress.iter().zip(&s_rk) {
            assert!((a - b).abs() < 1e-9 * peak);
        }
    }
    let late = model.recover(&state, 1e4).unwrap();
    assert!(rel(late.strain, eps_inf) < 1e-12);
}

#[test]
fn residual_after_release_reduces_to_eq_2_27_without_switching() {
    let (p, t_p, t_h) = (0.004, 3.0, 12.0);
    let m1 = ParallelType1::from_moduli(&MAXWELL3, 0.5).unwrap();
    let m2 = ParallelType2::from_moduli(&MAXWELL3).unwrap();
    let s1 = m1.push_hold_state(p, t_p, t_p + t_h);
    assert!(rel(s1.strain, p * t_p) < 1e-15);
    assert!(
        rel(
            m1.residual_strain_after_release(&s1).unwrap(),
            m1.residual_strain(p, t_p, t_h).unwrap()
        ) < 1e-12
    );
    let s2 = m2.push_hold_state(p, t_p, t_p + t_h);
    assert!(
        rel(
            m2.residual_strain_after_release(&s2).unwrap(),
            m2.residual_strain(p, t_p, t_h).unwrap()
        ) < 1e-12
    );
}

#[test]
fn parallel_type2_closed_forms_match_integration() {
    let (p, t_p, t_h) = (0.004, 3.0, 12.0);
    let model = ParallelType2::from_moduli(&MAXWELL3).unwrap();
    let run = rk4_push_hold(&MAXWELL3, 0.0, p, t_p, t_h, 1e-3);
    let peak = run.sigma.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (&t, &s) in run.t.iter().zip(&run.sigma).step_by(101) {
        assert!(
            (model.push_hold_stress(p, t_p, t) - s).abs() < 1e-9 * peak,
            "t = {t}"
        );
    }
    // no drop at t_p for type 2 (Eq. 2.28 and 2.21 agree there)
    assert!(rel(model.push_stress(p, t_p), model.hold_stress(p, t_p, t_p)) < 1e-14);
    assert!(rel(model.stress_integral(p, t_p, t_h).unwrap(), run.integral) < 1e-9);
    // release: elastic jump to Σσ = 0, then ε' = Σ r_i σ_i / Σ E_i
    let e_sum: f64 = MAXWELL3.iter().map(|b| b.0).sum();
    let mut sig = run.branch_at_release.clone();
    let jump = -sig.iter().sum::<f64>() / e_sum;
    for (s, b) in sig.iter_mut().zip(&MAXWELL3) {
        *s += b.0 * jump;
    }
    let n = MAXWELL3.len();
    let f = |y: &[f64]| -> Vec<f64> {
        let rate = MAXWELL3
            .iter()
            .zip(y)
            .map(|(b, s)| b.0 / b.1 * s)
            .sum::<f64>()
            / e_sum;
        let mut d: Vec<f64> = MAXWELL3
            .iter()
            .zip(y)
            .map(|(&(e, c), s)| e * rate - e / c * s)
            .collect();
        d.push(rate);
        d
    };
    let mut y = sig;
    y.push(p * t_p + jump);
    for _ in 0..150_000 {
        y = rk4(&f, &y, 2e-3);
    }
    let eps_inf = model.residual_strain(p, t_p, t_h).unwrap();
    assert!(rel(eps_inf, y[n]) < 1e-8, "{eps_inf} vs {}", y[n]);
}

#[test]
fn exact_stepper_matches_rk4_on_piecewise_linear_history() {
    let model = ParallelType1::from_moduli(&MAXWELL3, 0.5).unwrap();
    let mut state = ParallelState::relaxed(3, 0.0);
    let mut y = vec![0.0; 3];
    for (rate, dur) in [(0.01, 1.3), (-0.02, 0.7), (0.0, 2.0), (0.005, 4.0)] {
        let sigma = model.step(&mut state, rate, dur).unwrap();
        let f = |y: &[f64]| -> Vec<f64> {
            MAXWELL3
                .iter()
                .zip(y)
                .map(|(&(e, c), s)| e * rate - e / c * s)
                .collect()
        };
        for _ in 0..(dur / 1e-3).round() as usize {
            y = rk4(&f, &y, 1e-3);
        }
        let rk = y.iter().sum::<f64>() + 0.5 * rate;
        assert!((sigma - rk).abs() < 1e-10, "{sigma} vs {rk}");
    }
    assert!(rel(state.strain, 0.01 * 1.3 - 0.02 * 0.7 + 0.005 * 4.0) < 1e-12);
}

// --------------------------------------------------------- dual moduli

fn dual_params() -> FiveElementParams {
    FiveElementParams {
        e1: 2.0,
        e2: 3.0,
        c1: 10.0,
        c2: 2.0,
        c3: 0.5,
        alpha1: 6.0,
        alpha2: -0.5,
    }
}

#[test]
fn dual_moduli_element() {
    let d = DualModuliViscous::new(10.0, 6.0).unwrap();
    assert_eq!(d.modulus(Kappa::Load), 16.0);
    assert_eq!(d.modulus(Kappa::Unload), 4.0);
    assert_eq!(d.stress(Kappa::Load, 0.5), 8.0);
    assert_eq!(d.stress(Kappa::Unload, 0.5), 2.0);
    assert_eq!(Kappa::Load.value(), 1.0);
    assert_eq!(Kappa::Unload.value(), -1.0);
    let e = DualModuliViscous::from_load_unload(16.0, 4.0).unwrap();
    assert_eq!((e.c(), e.alpha()), (10.0, 6.0));
    assert!(DualModuliViscous::new(2.0, -1.5).is_ok());
    for (c, a) in [
        (1.0, 1.0),
        (1.0, -1.0),
        (1.0, 2.0),
        (-1.0, 0.0),
        (f64::NAN, 0.0),
        (f64::INFINITY, 0.0),
        (1.0, f64::NAN),
    ] {
        assert!(
            matches!(
                DualModuliViscous::new(c, a),
                Err(RheologyError::DualModuli { .. })
            ),
            "c = {c}, alpha = {a} accepted"
        );
    }
    assert!(DualModuliViscous::from_load_unload(0.0, 1.0).is_err());
}

#[test]
fn dual_moduli_stress_before_release_equals_single_moduli_with_c_load() {
    let prm = dual_params();
    let five = FiveElement1d::new(prm).unwrap();
    let single = ParallelType1::from_moduli(
        &[(prm.e1, prm.c1 + prm.alpha1), (prm.e2, prm.c2 + prm.alpha2)],
        prm.c3,
    )
    .unwrap();
    let (p, t_p, t_h) = (0.004, 3.0, 12.0);
    let t_r = t_p + t_h;
    for k in 0..=300 {
        let t = k as f64 * 0.05;
        assert!(
            rel(
                five.push_hold_stress(p, t_p, t),
                single.push_hold_stress(p, t_p, t)
            ) < 1e-15
                || single.push_hold_stress(p, t_p, t) == 0.0
        );
    }
    // piecewise-linear history that keeps moving after the switch
    let times = vec![0.0, 1.0, 3.0, 6.0, t_r, 17.0, 20.0, 25.0];
    let strains = vec![0.0, 0.004, 0.012, 0.012, 0.012, 0.006, 0.0, 0.003];
    let hist = StrainHistory::new(times.clone(), strains.clone()).unwrap();
    let dual = five.stress_response(&hist, Some(t_r));
    let plain = single.stress_response(&hist);
    for k in 0..times.len() {
        if times[k] <= t_r {
            assert_eq!(dual[k], plain[k], "knot {k} before release");
        } else {
            assert!(
                rel(dual[k], plain[k]) > 1e-3,
                "knot {k} after release should differ"
            );
        }
    }
    // after release the response is the unload model continuing from the release state
    let unload = five.model(Kappa::Unload);
    let mut state = ParallelState::relaxed(2, 0.0);
    for k in 1..times.len() {
        let rate = (strains[k] - strains[k - 1]) / (times[k] - times[k - 1]);
        let kappa = if times[k - 1] >= t_r {
            Kappa::Unload
        } else {
            Kappa::Load
        };
        let s = five
            .step(&mut state, rate, times[k] - times[k - 1], kappa)
            .unwrap();
        assert!(rel(s, dual[k]) < 1e-13, "knot {k}");
    }
    assert!(rel(unload.maxwell()[0].c(), prm.c1 - prm.alpha1) < 1e-15);
}

#[test]
fn dual_moduli_switch_inside_a_segment_matches_rk4() {
    let prm = dual_params();
    let five = FiveElement1d::new(prm).unwrap();
    let hist = StrainHistory::new(vec![0.0, 2.0, 5.0], vec![0.0, 0.01, 0.004]).unwrap();
    let t_s = 3.5; // inside the second segment
    let out = five.stress_response(&hist, Some(t_s));
    let mut y = vec![0.0, 0.0];
    let segs = [(0.005, 0.0, 2.0), (-0.002, 2.0, 5.0)];
    let mut t = 0.0;
    let h = 1e-3;
    for &(rate, _, tb) in &segs {
        while t < tb - 0.5 * h {
            let kappa = if t >= t_s - 1e-12 { -1.0 } else { 1.0 };
            let br = [
                (prm.e1, prm.c1 + kappa * prm.alpha1),
                (prm.e2, prm.c2 + kappa * prm.alpha2),
            ];
            let f = |y: &[f64]| -> Vec<f64> {
                br.iter()
                    .zip(y)
                    .map(|(&(e, c), s)| e * rate - e / c * s)
                    .collect()
            };
            y = rk4(&f, &y, h);
            t += h;
        }
    }
    let rk = y[0] + y[1] + prm.c3 * -0.002;
    assert!((out[2] - rk).abs() < 1e-10, "{} vs {rk}", out[2]);
}

#[test]
fn dual_moduli_residual_strain_matches_integration() {
    let prm = dual_params();
    let five = FiveElement1d::new(prm).unwrap();
    let (p, t_p, t_h) = (0.004, 3.0, 12.0);
    let load = [(prm.e1, prm.c1 + prm.alpha1), (prm.e2, prm.c2 + prm.alpha2)];
    let unload = [(prm.e1, prm.c1 - prm.alpha1), (prm.e2, prm.c2 - prm.alpha2)];
    let run = rk4_push_hold(&load, prm.c3, p, t_p, t_h, 1e-3);
    // no switching: Eq. 2.27 with c_load, checked against RK4 recovery with c_load
    let no_switch = five.residual_strain(p, t_p, t_h, false).unwrap();
    let (eps_load, _) =
        rk4_recover_type1(&load, prm.c3, p * t_p, &run.branch_at_release, 300.0, 2e-3);
    assert!(rel(no_switch, eps_load) < 1e-8, "{no_switch} vs {eps_load}");
    let sum_load = load.iter().map(|b| b.1).sum::<f64>() + prm.c3;
    assert!(rel(no_switch, run.integral / sum_load) < 1e-9);
    // switching at release: RK4 recovery with c_unload
    let switched = five.residual_strain(p, t_p, t_h, true).unwrap();
    let (eps_unload, _) = rk4_recover_type1(
        &unload,
        prm.c3,
        p * t_p,
        &run.branch_at_release,
        300.0,
        2e-3,
    );
    assert!(
        rel(switched, eps_unload) < 1e-8,
        "{switched} vs {eps_unload}"
    );
    assert!(
        rel(switched, no_switch) > 1e-2,
        "switching should change the residual strain"
    );
    // exact recovery converges to the same value
    let state = five.push_hold_state(p, t_p, t_p + t_h);
    let rec = five.recover(&state, 1e4, Kappa::Unload).unwrap();
    assert!(rel(rec.strain, switched) < 1e-10);
    // α = 0: switching makes no difference
    let plain = FiveElement1d::new(FiveElementParams::single(2.0, 3.0, 10.0, 2.0, 0.5)).unwrap();
    assert!(
        rel(
            plain.residual_strain(p, t_p, t_h, true).unwrap(),
            plain.residual_strain(p, t_p, t_h, false).unwrap()
        ) < 1e-13
    );
}

#[test]
fn thesis_sweets_material_1_push_hold_and_recovery() {
    // Table 6.13 material 1 (the default), Table 6.2 Mat. 1 protocol:
    // 0.2 mm/s on a 59.5 mm high object for 28.87 s, hold 182.06 s.
    let prm = FiveElementParams::default();
    let five = FiveElement1d::new(prm).unwrap();
    let (p, t_p, t_h) = (0.2 / 59.5, 28.87, 182.06);
    let load = [(prm.e1, prm.c1 + prm.alpha1), (prm.e2, prm.c2 + prm.alpha2)];
    let unload = [(prm.e1, prm.c1 - prm.alpha1), (prm.e2, prm.c2 - prm.alpha2)];
    let h = 1e-2;
    let run = rk4_push_hold(&load, prm.c3, p, 28.87, 182.06 - 0.0, h);
    let peak = run.sigma.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (&t, &s) in run.t.iter().zip(&run.sigma).step_by(211) {
        assert!(
            (five.push_hold_stress(p, t_p, t) - s).abs() < 1e-9 * peak,
            "t = {t}"
        );
    }
    let (eps_rk, _) =
        rk4_recover_type1(&unload, prm.c3, p * t_p, &run.branch_at_release, 60.0, 5e-4);
    let switched = five.residual_strain(p, t_p, t_h, true).unwrap();
    assert!(rel(switched, eps_rk) < 1e-7, "{switched} vs {eps_rk}");
    let unswitched = five.residual_strain(p, t_p, t_h, false).unwrap();
    // unloading moduli are much smaller: more of the strain stays
    assert!(switched > unswitched);
    assert!(switched < p * t_p);
}

// -------------------------------------------------- invalid parameters

#[test]
fn invalid_parameters_are_rejected() {
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(matches!(
            Elastic::new(bad),
            Err(RheologyError::NonPositive { .. })
        ));
        assert!(matches!(
            Viscous::new(bad),
            Err(RheologyError::NonPositive { .. })
        ));
        assert!(Maxwell::new(bad, 1.0).is_err() && Maxwell::new(1.0, bad).is_err());
        assert!(Kelvin::new(bad, 1.0).is_err() && Kelvin::new(1.0, bad).is_err());
        assert!(SerialType1::from_moduli(&[(1.0, 1.0), (1.0, bad)], 1.0).is_err());
        assert!(SerialType1::from_moduli(&[(1.0, 1.0)], bad).is_err());
        assert!(SerialType2::from_moduli(&[(1.0, 1.0)], bad, 1.0).is_err());
        assert!(ParallelType1::from_moduli(&[(bad, 1.0)], 1.0).is_err());
        assert!(ParallelType2::from_moduli(&[(1.0, bad)]).is_err());
        let mut prm = dual_params();
        prm.e2 = bad;
        assert!(FiveElement1d::new(prm).is_err());
        let mut prm = dual_params();
        prm.c3 = bad;
        assert!(prm.validate().is_err());
    }
    let msg = Kelvin::new(1.0, -2.0).unwrap_err().to_string();
    assert!(msg.contains("Kelvin") && msg.contains('c'), "{msg}");
    assert!(ParallelType2::from_moduli(&[]).is_err());
    let mut prm = dual_params();
    prm.alpha1 = prm.c1;
    assert!(matches!(
        FiveElement1d::new(prm),
        Err(RheologyError::DualModuli { .. })
    ));
    prm.alpha1 = -prm.c1 - 1.0;
    assert!(FiveElement1d::new(prm).is_err());
    assert!(FiveElementParams::default().validate().is_ok());
    // histories and protocol inputs
    assert!(StrainHistory::new(vec![0.0, 1.0, 1.0], vec![0.0; 3]).is_err());
    assert!(StrainHistory::new(vec![0.0, 1.0], vec![0.0]).is_err());
    assert!(StrainHistory::new(vec![0.0, f64::NAN], vec![0.0, 0.0]).is_err());
    assert!(StrainHistory::push_hold(0.01, 0.0, 1.0).is_err());
    let five = FiveElement1d::new(dual_params()).unwrap();
    assert!(five.residual_strain(0.01, -1.0, 1.0, true).is_err());
    assert!(five.residual_strain(f64::NAN, 1.0, 1.0, false).is_err());
    assert!(five.push_hold_stress(0.01, -1.0, 0.5).is_nan());
    let mut wrong = ParallelState::relaxed(3, 0.0);
    assert!(five.step(&mut wrong, 0.01, 0.1, Kappa::Load).is_err());
    let mut ok = ParallelState::relaxed(2, 0.0);
    assert!(five.step(&mut ok, 0.01, -0.1, Kappa::Load).is_err());
    assert!(ConstitutiveLaw::new(vec![0.0, 0.0], vec![1.0]).is_err());
    assert!(ConstitutiveLaw::new(vec![1.0], vec![f64::NAN]).is_err());
}

#[test]
fn push_hold_history_reproduces_closed_form_at_knots() {
    let five = FiveElement1d::new(dual_params()).unwrap();
    let (p, t_p, t_h) = (0.004, 3.0, 12.0);
    let hist = StrainHistory::push_hold(p, t_p, t_h).unwrap();
    let out = five.stress_response(&hist, Some(t_p + t_h));
    assert!(rel(out[0], five.push_hold_stress(p, t_p, 0.0)) < 1e-15);
    assert!(rel(out[1], five.push_hold_stress(p, t_p, t_p)) < 1e-13);
    assert!(rel(out[2], five.push_hold_stress(p, t_p, t_p + t_h)) < 1e-12);
}
