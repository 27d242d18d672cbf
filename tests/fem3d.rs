//! 3D tetrahedral objects and the scenes of thesis 3.2.3: 3D slab vs 2D plane
//! strain, Cauchy vs Green sweeps, 3D mesh convergence, push-and-roll.
//! Figures are printed (`cargo test --release --test fem3d -- --nocapture`).

use rheograsp::fem::{
    ConstraintSet, FeModel, ImplicitSolver, ModelOptions, State, StrainMeasure, Trajectory,
};
use rheograsp::material::{FiveElement, MaterialPresets};
use rheograsp::mesh::structured::{rectangle, DiagonalPattern};
use rheograsp::scenario::study::{
    displacement_sweep, force_sweep, push_and_roll, slab_3d, sweets1_protocol, sweets1_slab,
    PushRollContact, PushRollSpec, SweepSpec,
};
use rheograsp::trial::protocol::{run_protocol, IntegratorSettings};

fn sweets1() -> FiveElement {
    MaterialPresets::shipped()
        .get("sweets-1-dual")
        .unwrap()
        .params
}

/// Bottom force history of a push (whole top, `d` in `tp`) and hold, with
/// optional extra rows; fixed step `dt`.
fn push_force<const D: usize>(
    m: &FeModel<D>,
    extra: impl Fn(&mut ConstraintSet),
    d: f64,
    tp: f64,
    t_end: f64,
    dt: f64,
) -> Vec<(f64, f64)> {
    let mut cons = ConstraintSet::new();
    let gb = cons.group("bottom");
    let gp = cons.group("pusher");
    for &n in m.mesh.node_set("bottom") {
        for k in 0..D {
            cons.prescribe(n * D + k, Trajectory::constant(0.0), gb);
        }
    }
    for &n in m.mesh.node_set("top") {
        for k in 0..D {
            let t = if k == D - 1 {
                Trajectory::ramp_hold(0.0, -d / tp, 0.0, tp)
            } else {
                Trajectory::constant(0.0)
            };
            cons.prescribe(n * D + k, t, gp);
        }
    }
    extra(&mut cons);
    let mut st = State::rest(m.n_dofs(), m.n_elements(), FeModel::<D>::NV);
    let mut solver = ImplicitSolver::new();
    let f = vec![0.0; m.n_dofs()];
    let mut out = Vec::new();
    while st.t < t_end - 1e-9 {
        let (n, rep) = solver.step(m, &cons, &st, dt, &f).unwrap();
        assert!(rep.newton_converged);
        st = n;
        out.push((st.t, cons.group_forces(D, &rep.multipliers)[gb][D - 1]));
    }
    out
}

/// A 3D slab whose faces normal to the thickness (front, back) are held in
/// plane (u_y = 0) reproduces the 2D plane-strain forces (same W × H mesh
/// resolution, thickness T) within 2 %, for each strain measure.
#[test]
fn slab_3d_plane_strain_matches_2d() {
    let (w, t, h) = (0.058, 0.012, 0.0595);
    let mass = 0.05243;
    let mat = sweets1();
    for s in [
        StrainMeasure::Cauchy,
        StrainMeasure::Green,
        StrainMeasure::Corotational,
    ] {
        let m3 = slab_3d([w, t, h], mass, [8, 1, 8], mat, s).unwrap();
        let mesh2 = rectangle(w, h, 8, 8, DiagonalPattern::Symmetric).unwrap();
        let m2 = FeModel::new(
            mesh2,
            vec![mat],
            vec![mass / (w * t * h)],
            ModelOptions {
                thickness: t,
                strain: s,
                ..ModelOptions::default()
            },
        )
        .unwrap();
        let front: Vec<usize> = m3.mesh.node_set("front").to_vec();
        let back: Vec<usize> = m3.mesh.node_set("back").to_vec();
        let hold = |c: &mut ConstraintSet| {
            let g = c.group("plane");
            for &n in front.iter().chain(&back) {
                // only rows not already fixed by bottom/top (keep the KKT regular)
                let z = n / (9 * 2);
                if z != 0 && z != 8 {
                    c.prescribe(n * 3 + 1, Trajectory::constant(0.0), g);
                }
            }
        };
        // 10 % compression in 5 s, hold 5 s
        let f3 = push_force(&m3, hold, 0.006, 5.0, 10.0, 0.25);
        let f2 = push_force(&m2, |_| {}, 0.006, 5.0, 10.0, 0.25);
        let mut worst: f64 = 0.0;
        for ((t3, a), (_, b)) in f3.iter().zip(&f2) {
            let rel = (a - b).abs() / b.abs();
            worst = worst.max(rel);
            assert!(rel < 0.02, "{s:?} t = {t3}: 3D {a} N vs 2D {b} N ({rel})");
        }
        println!(
            "{s:?}: 3D plane-held vs 2D plane strain bottom force: peak 3D {:.5} N, 2D {:.5} N, worst rel. diff {:.3} %",
            f3.iter().map(|x| x.1).fold(0.0, f64::max),
            f2.iter().map(|x| x.1).fold(0.0, f64::max),
            100.0 * worst
        );
    }
}

/// Cauchy and Green agree within 0.5 % at 0.1 % strain (whole top pushed)
/// and their difference grows with the input (Figs. 3.4, 3.5): Cauchy is
/// proportional to the input, Green is not.
#[test]
fn cauchy_green_sweeps() {
    let spec = SweepSpec {
        pushed_nodes: usize::MAX,
        ..SweepSpec::default()
    };
    let small = [1e-4]; // 0.1 % of the 0.1 m height
    let c = displacement_sweep(StrainMeasure::Cauchy, &spec, &small).unwrap();
    let g = displacement_sweep(StrainMeasure::Green, &spec, &small).unwrap();
    let rel = (c[0].loaded_output - g[0].loaded_output).abs() / c[0].loaded_output.abs();
    println!(
        "0.1 % strain: Cauchy {:.6e} N, Green {:.6e} N, rel. diff {:.4} %",
        c[0].loaded_output,
        g[0].loaded_output,
        100.0 * rel
    );
    assert!(rel < 0.005);

    // Fig. 3.4: 3 top nodes pushed 0.01 .. 0.04 m
    let spec = SweepSpec::default();
    let ds = [0.01, 0.02, 0.03, 0.04];
    let c = displacement_sweep(StrainMeasure::Cauchy, &spec, &ds).unwrap();
    let g = displacement_sweep(StrainMeasure::Green, &spec, &ds).unwrap();
    let mut prev = 0.0;
    println!("Fig. 3.4 displacement sweep (bottom force at end of push, residual dent):");
    for (pc, pg) in c.iter().zip(&g) {
        let diff = (pc.loaded_output - pg.loaded_output).abs() / pc.loaded_output.abs();
        println!(
            "  d = {:.2} m: Cauchy {:.5} N / {:.5} m, Green {:.5} N / {:.5} m, force diff {:.2} %",
            pc.input,
            pc.loaded_output,
            pc.residual,
            pg.loaded_output,
            pg.residual,
            100.0 * diff
        );
        // Cauchy: linear in the input
        let lin = pc.loaded_output / c[0].loaded_output;
        assert!((lin - pc.input / c[0].input).abs() < 1e-6 * lin);
        assert!(diff > prev, "difference must grow with the input");
        prev = diff;
    }
    assert!(
        prev > 0.03,
        "Green must depart from Cauchy at 40 % local strain"
    );

    // Fig. 3.5: corner pulled up by 0.01 .. 0.04 N
    let fs = [0.01, 0.02, 0.03, 0.04];
    let c = force_sweep(StrainMeasure::Cauchy, &spec, &fs).unwrap();
    let g = force_sweep(StrainMeasure::Green, &spec, &fs).unwrap();
    let mut prev = 0.0;
    println!("Fig. 3.5 force sweep (corner lift at end of pull, residual):");
    for (pc, pg) in c.iter().zip(&g) {
        let diff = (pc.loaded_output - pg.loaded_output).abs() / pc.loaded_output.abs();
        println!(
            "  F = {:.2} N: Cauchy {:.5} m / {:.5} m, Green {:.5} m / {:.5} m, diff {:.2} %",
            pc.input,
            pc.loaded_output,
            pc.residual,
            pg.loaded_output,
            pg.residual,
            100.0 * diff
        );
        let lin = pc.loaded_output / c[0].loaded_output;
        assert!((lin - pc.input / c[0].input).abs() < 1e-6 * lin);
        assert!(diff > prev);
        prev = diff;
    }
}

/// Push-and-roll (Figs. 3.6, 3.7) with kinematic contact: after recovery
/// the Green and co-rotational discs keep their area within 2 %, the Cauchy
/// disc grows.
#[test]
fn push_and_roll_area() {
    let spec = PushRollSpec {
        contact: PushRollContact::Kinematic,
        ..PushRollSpec::default()
    };
    let mut ratios = Vec::new();
    let mut maxes = Vec::new();
    for s in [
        StrainMeasure::Cauchy,
        StrainMeasure::Green,
        StrainMeasure::Corotational,
    ] {
        let r = push_and_roll(s, &spec).unwrap();
        println!(
            "push-and-roll {s:?}: area ratio pushed {:.4}, rolled {:.4}, final {:.4}, max {:.4}; mean rotation after rolling {:.1} deg; {} elements, {} steps",
            r.area_pushed / r.area_initial,
            r.area_rolled / r.area_initial,
            r.area_ratio_final,
            r.area_ratio_max,
            r.rotation_rolled.to_degrees(),
            r.mesh.n_elements(),
            r.steps
        );
        ratios.push(r.area_ratio_final);
        maxes.push(r.area_ratio_max);
    }
    // Cauchy: the disc grows during rolling (spurious expansion, Fig. 3.6)
    // and ends larger than it started; Green / co-rotational never exceed
    // the initial area and end within 2 % of it.
    assert!(
        maxes[0] > 1.03,
        "Cauchy disc should grow while rolling: {}",
        maxes[0]
    );
    assert!(
        ratios[0] > 1.0,
        "Cauchy disc should end larger: {}",
        ratios[0]
    );
    assert!(maxes[1] < 1.0 + 1e-6 && maxes[2] < 1.0 + 1e-6, "{maxes:?}");
    assert!((ratios[1] - 1.0).abs() < 0.02, "Green: {}", ratios[1]);
    assert!(
        (ratios[2] - 1.0).abs() < 0.02,
        "co-rotational: {}",
        ratios[2]
    );
}

/// 3D mesh convergence of the sweets material 1 slab (Cauchy, shortened
/// hold): the peak bottom force converges (successive differences shrink).
#[test]
fn sweets_slab_3d_convergence() {
    let mut spec = sweets1_protocol();
    spec.t_hold = 20.0;
    spec.t_recover = 10.0;
    let integ = IntegratorSettings {
        dt: Some(0.5),
        ..IntegratorSettings::default()
    };
    let mut peaks = Vec::new();
    for div in [[2, 1, 2], [4, 1, 4], [8, 2, 8]] {
        let m = sweets1_slab(div, StrainMeasure::Cauchy).unwrap();
        let r = run_protocol(&m, &spec, &integ, 1.0, &[], |_| {}).unwrap();
        println!(
            "sweets-1 3D {:?} ({} tets): peak bottom force {:.5} N, at end of hold {:.5} N, residual {:.4} mm",
            div,
            m.n_elements(),
            r.peak_bottom_force,
            r.bottom_force_end_of_hold,
            1e3 * r.residual_top_center
        );
        peaks.push(r.peak_bottom_force);
    }
    let d1 = (peaks[1] - peaks[0]).abs();
    let d2 = (peaks[2] - peaks[1]).abs();
    println!(
        "successive differences {d1:.5} N, {d2:.5} N (ratio {:.2})",
        d1 / d2
    );
    assert!(d2 < 0.6 * d1, "no convergence: {peaks:?}");
}
