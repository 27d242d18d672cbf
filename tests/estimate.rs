#![allow(clippy::needless_range_loop)]
//! Parameter estimation (thesis 5.2, 6.3) on synthetic experiments from
//! known parameters. The noise-free exact-recovery test makes its data with
//! a model written in the test (no `estimate::calc`); the others fit FE
//! protocol runs (implicit dynamics, exponential branch update) with the
//! quasi-static closed forms. Every parameter (γ, E1, E2, c1, c2, and the
//! α's for dual moduli) is checked against the truth in canonical branch
//! order (slow branch first), never the fitter's self-reported error.

mod common;

use rheograsp::estimate::calc::{self, Push};
use rheograsp::estimate::experiment::{load_experiment, write_experiment, Experiment};
use rheograsp::estimate::fields::{experiment_model, Interpolator, QuasiStatic};
use rheograsp::estimate::synth::{synthesize, SynthOptions};
use rheograsp::estimate::*;
use rheograsp::material::{FiveElement, MaterialPresets};
use rheograsp::trial::config::load_trial;
use rheograsp::trial::protocol::{run_protocol, IntegratorSettings};
use std::path::Path;

fn trial(name: &str) -> rheograsp::trial::config::ResolvedTrial {
    load_trial(Path::new(&format!("config/trials/{name}.toml"))).expect("shipped trial")
}

fn synth(name: &str, noise_f: f64, noise_m: f64, t_recover: Option<f64>, seed: u64) -> Experiment {
    synthesize(
        &trial(name),
        &SynthOptions {
            noise_force: noise_f,
            noise_markers: noise_m,
            seed,
            force_interval: Some(1.0),
            t_recover,
            ..Default::default()
        },
    )
    .expect("synth")
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// Canonical order of a true parameter set (slow branch first).
fn canon(m: &FiveElement) -> [f64; 4] {
    canonical([m.E1, m.E2, m.c1 + m.alpha1, m.c2 + m.alpha2], None).0
}

fn check_params(est: &Estimate, truth: &FiveElement, tol: f64, what: &str) {
    let t = canon(truth);
    let e = [est.E1, est.E2, est.c1 + est.alpha1, est.c2 + est.alpha2];
    assert!(
        (est.gamma - truth.gamma).abs() < 0.005,
        "{what}: gamma {} vs {}",
        est.gamma,
        truth.gamma
    );
    for (k, name) in ["E1", "E2", "c1", "c2"].iter().enumerate() {
        assert!(
            rel(e[k], t[k]) < tol,
            "{what}: {name} = {} vs true {} (rel {:.3e})",
            e[k],
            t[k],
            rel(e[k], t[k])
        );
    }
}

#[test]
fn unit_field_closed_form_at_zero_poisson_and_derivatives() {
    // γ = 0, top and bottom clamped: u = (0, −y/H) exactly, k = W T / H.
    let exp = synth("clay-red-08-sumc", 0.0, 0.0, None, 1);
    let qs = QuasiStatic::new(&exp).unwrap();
    let f = qs.field(1e-12, false).unwrap();
    let (w, h, t) = (exp.object.width, exp.object.height, exp.object.thickness);
    assert!(
        rel(f.k, w * t / h) < 1e-9,
        "k(0) = {} vs W T / H = {}",
        f.k,
        w * t / h
    );
    for (n, x) in qs.model.mesh.nodes.iter().enumerate() {
        assert!(f.u[2 * n].abs() < 1e-12);
        assert!((f.u[2 * n + 1] + x[1] / h).abs() < 1e-12);
    }
    // analytic γ-derivatives against central differences
    let g = 0.3;
    let f = qs.field(g, true).unwrap();
    let (fp, fm) = (
        qs.field(g + 1e-5, false).unwrap(),
        qs.field(g - 1e-5, false).unwrap(),
    );
    let du = f.du.as_ref().unwrap();
    for d in 0..du.len() {
        let fd = (fp.u[d] - fm.u[d]) / 2e-5;
        assert!(
            (du[d] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
            "du[{d}] {} vs {fd}",
            du[d]
        );
    }
    let fdk = (fp.k - fm.k) / 2e-5;
    assert!(rel(f.dk.unwrap(), fdk) < 1e-5);
    // Poisson effect: markers at mid-height bulge outward on both sides
    let it = Interpolator::new(&qs.model, &[[0.1 * w, 0.5 * h], [0.9 * w, 0.5 * h]]).unwrap();
    let v = it.eval(&f.u);
    assert!(v[0][0] < 0.0 && v[1][0] > 0.0 && (v[0][0] + v[1][0]).abs() < 1e-12);
}

#[test]
fn calculated_force_agrees_with_fe_protocol() {
    // F = k(γ) σ1D(t) (Eqs. 5.4, 5.5) against the FE protocol trial (implicit).
    for name in ["clay-red-08-sumc", "sweets-1-free"] {
        let tr = trial(name);
        let exp = synth(name, 0.0, 0.0, None, 1);
        let m = tr.material;
        let model = experiment_model(&exp, m).unwrap();
        let mut spec = exp.protocol.clone();
        spec.t_recover = 0.0;
        let r = run_protocol(
            &model,
            &spec,
            &IntegratorSettings::default(),
            0.5,
            &[],
            |_| {},
        )
        .unwrap();
        let qs = QuasiStatic::new(&exp).unwrap();
        let k = qs.field(m.gamma, false).unwrap().k;
        let push = Push {
            v: spec.velocity,
            t_push: spec.t_push,
            t_hold: spec.t_hold,
            k,
            c3: m.c3,
        };
        let p = [m.E1, m.E2, m.c1, m.c2];
        let peak = r.peak_bottom_force;
        let mut worst: f64 = 0.0;
        for (&t, &f) in r.t.iter().zip(&r.bottom_force) {
            if t > 0.5 {
                worst = worst.max((calc::force(&push, &p, t) - f).abs() / peak);
            }
        }
        assert!(
            worst < 0.01,
            "{name}: calc vs FE force differ by {:.3}% of the peak",
            100.0 * worst
        );
    }
}

/// An experiment made by a model written here, independently of the fitter:
/// the force is k(γ)·σ₁(t) with σ₁ from the thesis's Eqs. 2.20/2.21
/// (`common::branch_stresses_1d`) and k from the thesis's connection
/// matrices (Eqs. 3.12–3.14, `common::thesis_m_gamma`, dense LU); the held
/// and final marker positions are the unit quasi-static field (same dense
/// solve) times the applied displacement and the 1D free recovery
/// (`common::free_recovery_1d`), interpolated barycentrically here. Nothing
/// of `estimate::calc` or `estimate::fields` is used to make the data.
fn closed_form_experiment(truth: &FiveElement) -> Experiment {
    let mut exp = synth("clay-red-08-sumc", 0.0, 0.0, Some(300.0), 1);
    let o = &exp.object;
    let model = common::rect_model(
        o.width,
        o.height,
        o.thickness,
        o.mass,
        exp.model.mesh[0],
        exp.model.mesh[1],
        *truth,
    );
    let m = common::thesis_m_gamma(&model, truth.gamma, o.thickness);
    let (k, vhat) = common::quasi_static_field(&model, &m, model.mesh.node_set("top"));
    let pr = exp.protocol.clone();
    let t_rel = pr.t_release();
    exp.force = exp
        .t
        .iter()
        .map(|&t| {
            if t <= t_rel {
                k * common::sigma_1d(truth, pr.velocity, pr.t_push, t)
            } else {
                0.0
            }
        })
        .collect();
    let d = pr.velocity * pr.t_push;
    let s = common::free_recovery_1d(truth, pr.velocity, pr.t_push, pr.t_hold, pr.t_recover);
    for mk in exp.markers.iter_mut() {
        let u = common::interpolate_2d(&model, vhat.as_slice(), mk.x0).expect("marker inside");
        mk.held = [mk.x0[0] + d * u[0], mk.x0[1] + d * u[1]];
        mk.fin = [mk.x0[0] + s * u[0], mk.x0[1] + s * u[1]];
    }
    exp
}

#[test]
fn noise_free_calculation_based_fit_is_exact_from_every_start() {
    let truth = FiveElement::single(0.2902, 3.7730e4, 8.0916e4, 9.2022e6, 4.9380e5, 100.0);
    let exp = closed_form_experiment(&truth);
    for constraint in [Constraint::None, Constraint::SumC] {
        let r = estimate(
            &exp,
            &EstimateOptions {
                constraint,
                ..Default::default()
            },
        )
        .unwrap();
        check_params(&r.estimate, &truth, 1e-6, &format!("{constraint:?}"));
        assert!((r.estimate.gamma - truth.gamma).abs() < 1e-8);
        let starts = r.steps["force_fit"]["starts"].as_array().unwrap();
        let mut converged = 0;
        for s in starts {
            let res = &s["result"];
            let e1 = res["E1"].as_f64().unwrap();
            let c1 = res["c1"].as_f64().unwrap();
            if rel(e1, truth.E1) < 1e-5 && rel(c1, truth.c1) < 1e-5 {
                converged += 1;
            }
            // canonical order: branch 1 is the slower one
            let r1 = e1 / c1;
            let r2 = res["E2"].as_f64().unwrap() / res["c2"].as_f64().unwrap();
            assert!(r1 <= r2, "start result not in canonical order: {res}");
        }
        // Table 6.6 / 6.8: all (or all but one) starts reach the global minimum
        assert!(
            converged + 1 >= starts.len(),
            "{constraint:?}: only {converged} of {} starts converged",
            starts.len()
        );
    }
}

#[test]
fn gamma_search_converges_in_a_handful_of_iterations() {
    let exp = synth("clay-red-08-sumc", 0.0, 1e-5, None, 3);
    let r = estimate(&exp, &EstimateOptions::default()).unwrap();
    let starts = r.steps["gamma"]["starts"].as_array().unwrap();
    assert_eq!(starts.len(), 3);
    let gs: Vec<f64> = starts
        .iter()
        .map(|s| s["result"]["gamma"].as_f64().unwrap())
        .collect();
    for (s, g0) in starts.iter().zip([0.15, 0.25, 0.35]) {
        assert_eq!(s["initial"]["gamma"].as_f64().unwrap(), g0);
        let it = s["iterations"].as_u64().unwrap();
        assert!((1..=8).contains(&it), "gamma from {g0}: {it} iterations");
        // objective decreases monotonically along the history
        let h: Vec<f64> = s["history"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert!(h.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-12)));
    }
    assert!(gs.iter().all(|g| (g - gs[0]).abs() < 1e-6), "{gs:?}");
    assert!((gs[0] - 0.2902).abs() < 0.005);
}

#[test]
fn noisy_synthetic_recovery_both_methods_both_constraints() {
    // clay red-08 (Table 6.9 parameters), σ_F = 5 mN (0.08 % of the peak),
    // σ_markers = 20 µm; long recovery so that Eq. 5.2 applies.
    let tr = trial("clay-red-08-sumc");
    let exp = synth("clay-red-08-sumc", 0.005, 2e-5, Some(400.0), 7);
    let mut calc_est = Vec::new();
    for constraint in [Constraint::None, Constraint::SumC] {
        let rc = estimate(
            &exp,
            &EstimateOptions {
                constraint,
                ..Default::default()
            },
        )
        .unwrap();
        check_params(
            &rc.estimate,
            &tr.material,
            0.03,
            &format!("calc {constraint:?}"),
        );
        let rs = estimate(
            &exp,
            &EstimateOptions {
                constraint,
                method: ForceMethod::Sim,
                max_starts: Some(1),
                ..Default::default()
            },
        )
        .unwrap();
        check_params(
            &rs.estimate,
            &tr.material,
            0.03,
            &format!("sim {constraint:?}"),
        );
        // the two methods agree (Table 6.6 vs 6.5 / 6.8 vs 6.7)
        let a = [
            rc.estimate.E1,
            rc.estimate.E2,
            rc.estimate.c1,
            rc.estimate.c2,
        ];
        let b = [
            rs.estimate.E1,
            rs.estimate.E2,
            rs.estimate.c1,
            rs.estimate.c2,
        ];
        for k in 0..4 {
            assert!(
                rel(a[k], b[k]) < 0.01,
                "{constraint:?}: calc {a:?} vs sim {b:?}"
            );
        }
        calc_est.push(rc);
    }
    // sweets material 1 (Table 6.12), unconstrained
    let tr = trial("sweets-1-free");
    let exp = synth("sweets-1-free", 0.002, 2e-5, None, 11);
    let r = estimate(&exp, &EstimateOptions::default()).unwrap();
    check_params(&r.estimate, &tr.material, 0.03, "sweets calc free");
}

#[test]
fn sum_c_reproduces_the_final_shape_of_a_single_moduli_object() {
    // recovery 60 s (incomplete): the fitted parameters, simulated with the
    // FE protocol, must reproduce the measured top residual within 2 %.
    let tr = trial("clay-red-08-sumc");
    let exp = synth("clay-red-08-sumc", 0.0, 0.0, None, 1);
    let r = estimate(
        &exp,
        &EstimateOptions {
            constraint: Constraint::SumC,
            ..Default::default()
        },
    )
    .unwrap();
    let mut check = tr.clone();
    check.material = r.estimate.material();
    let run = rheograsp::trial::output::run_trial(&check, |_| {}).unwrap();
    let measured = r.fit["top_residual_measured"].as_f64().unwrap();
    let truth = exp.provenance.as_ref().unwrap()["residual_top_center"]
        .as_float()
        .unwrap();
    assert!(
        rel(measured, truth) < 0.01,
        "marker fit of the top residual {measured} vs FE {truth}"
    );
    assert!(
        rel(run.result.residual_top_center, measured) < 0.02,
        "FE residual with the estimate {} vs measured {measured}",
        run.result.residual_top_center
    );
}

#[test]
fn dual_moduli_reproduce_force_and_final_shape_where_one_set_cannot() {
    let tr = trial("sweets-1-dual");
    let exp = synth("sweets-1-dual", 0.002, 1e-5, None, 5);
    let peak = exp.force.iter().cloned().fold(0.0, f64::max);
    let measured = exp.provenance.as_ref().unwrap()["residual_top_center"]
        .as_float()
        .unwrap();
    let run_with = |m: FiveElement| {
        let mut t = tr.clone();
        t.material = m;
        rheograsp::trial::output::run_trial(&t, |_| {})
            .unwrap()
            .result
    };
    // single set, free: force fine, final shape wrong
    let free = estimate(&exp, &EstimateOptions::default()).unwrap();
    assert!(free.fit["force_rms"].as_f64().unwrap() < 0.01 * peak);
    let rf = run_with(free.estimate.material());
    assert!(
        rel(rf.residual_top_center, measured) > 0.5,
        "free fit residual {} vs {measured}",
        rf.residual_top_center
    );
    // single set with Σc: final shape fine, force wrong
    let sumc = estimate(
        &exp,
        &EstimateOptions {
            constraint: Constraint::SumC,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(sumc.fit["force_rms"].as_f64().unwrap() > 0.1 * peak);
    // dual: both
    let dual = estimate(
        &exp,
        &EstimateOptions {
            dual: true,
            ..Default::default()
        },
    )
    .unwrap();
    let e = dual.estimate;
    // the final shape fixes one combination of (c1_unload, c2_unload) only
    // (it is one scalar times the held-shape field), so the individual signs
    // of α are not determined by the data; the unloading viscosity as a
    // whole must drop (more residual than the loading set would leave)
    assert!(
        e.alpha1 + e.alpha2 > 0.0,
        "Σc_unload < Σc_load expected: {e:?}"
    );
    let rd = run_with(e.material());
    assert!(
        rel(rd.residual_top_center, measured) < 0.02,
        "dual residual {} vs {measured}",
        rd.residual_top_center
    );
    assert!(rel(rd.peak_bottom_force, peak) < 0.01);
    assert!(rel(rd.bottom_force_end_of_hold, rf.bottom_force_end_of_hold) < 0.01);
    // loading moduli c + α are those of the force fit
    assert!(
        rel(e.c1 + e.alpha1, free.estimate.c1) < 1e-9
            && rel(e.c2 + e.alpha2, free.estimate.c2) < 1e-9
    );
}

#[test]
fn outputs_preset_accepted_by_trials_and_report_fields() {
    let exp = synth("sweets-1-free", 0.002, 1e-5, None, 2);
    let r = estimate(
        &exp,
        &EstimateOptions {
            preset_name: "my-sweets".into(),
            ..Default::default()
        },
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let files = write_estimate_outputs(dir.path(), &r).unwrap();
    for f in [
        "my-sweets.toml",
        "report.json",
        "force.svg",
        "markers.svg",
        "convergence.svg",
        "gamma_convergence.svg",
    ] {
        assert!(files.iter().any(|p| p.ends_with(f)), "{f} missing");
        assert!(dir.path().join(f).metadata().unwrap().len() > 100);
    }
    let set = MaterialPresets::load(&dir.path().join("my-sweets.toml")).unwrap();
    let p = set.get("my-sweets").unwrap().params;
    assert!(rel(p.E1, r.estimate.E1) < 1e-12 && rel(p.c2, r.estimate.c2) < 1e-12);
    // a trial referring to the file as is
    let text = std::fs::read_to_string("config/trials/sweets-1-free.toml")
        .unwrap()
        .replace("preset = \"sweets-1-free\"", "file = \"my-sweets.toml\"");
    std::fs::write(dir.path().join("t.toml"), text).unwrap();
    let t = load_trial(&dir.path().join("t.toml")).unwrap();
    assert_eq!(t.material, p);
    let rep: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("report.json")).unwrap()).unwrap();
    for k in [
        "gamma", "E1", "E2", "c1", "c2", "c3", "alpha1", "alpha2", "sum_c",
    ] {
        assert!(rep["estimate"][k].is_number(), "estimate.{k}");
    }
    let sc = rep["estimate"]["sum_c"].as_f64().unwrap();
    assert!(rel(sc, r.estimate.c1 + r.estimate.c2 + r.estimate.c3) < 1e-12);
    for s in rep["steps"]["force_fit"]["starts"].as_array().unwrap() {
        for k in ["initial", "objective", "iterations", "wall_time", "history"] {
            assert!(!s[k].is_null(), "start field {k}");
        }
        assert_eq!(
            s["history"].as_array().unwrap().len() as u64,
            s["iterations"].as_u64().unwrap() + 1
        );
    }
}

#[test]
fn synth_noise_seed_and_round_trip() {
    let clean = synth("clay-red-08-sumc", 0.0, 0.0, None, 1);
    let a = synth("clay-red-08-sumc", 0.02, 1e-4, None, 42);
    let b = synth("clay-red-08-sumc", 0.02, 1e-4, None, 42);
    let c = synth("clay-red-08-sumc", 0.02, 1e-4, None, 43);
    assert_eq!(a, b);
    assert_ne!(a.force, c.force);
    let df: Vec<f64> = a
        .force
        .iter()
        .zip(&clean.force)
        .map(|(x, y)| x - y)
        .collect();
    let sd = (df.iter().map(|v| v * v).sum::<f64>() / df.len() as f64).sqrt();
    assert!(rel(sd, 0.02) < 0.2, "force noise sd {sd}");
    let dm: Vec<f64> = a
        .markers
        .iter()
        .zip(&clean.markers)
        .flat_map(|(p, q)| {
            [
                p.held[0] - q.held[0],
                p.fin[1] - q.fin[1],
                p.x0[0] - q.x0[0],
            ]
        })
        .collect();
    let sd = (dm.iter().map(|v| v * v).sum::<f64>() / dm.len() as f64).sqrt();
    assert!(rel(sd, 1e-4) < 0.25, "marker noise sd {sd}");
    assert_eq!(a.markers.len(), 25);
    assert!(a.t.iter().all(|&t| t <= a.protocol.t_release() + 1e-9));
    let dir = tempfile::tempdir().unwrap();
    write_experiment(dir.path(), &a).unwrap();
    let mut back = load_experiment(dir.path()).unwrap();
    back.dir.clear();
    assert_eq!(back, a);
}

fn err_of(dir: &Path) -> String {
    load_experiment(dir).expect_err("must fail").to_string()
}

#[test]
fn bad_input_errors_name_file_and_line() {
    let exp = synth("clay-red-08-sumc", 0.0, 0.0, None, 1);
    let base = tempfile::tempdir().unwrap();
    let fresh = |tag: &str| {
        let d = base.path().join(tag);
        write_experiment(&d, &exp).unwrap();
        d
    };
    let edit = |d: &Path, file: &str, f: &dyn Fn(String) -> String| {
        let p = d.join(file);
        std::fs::write(&p, f(std::fs::read_to_string(&p).unwrap())).unwrap();
    };
    // missing column
    let d = fresh("missing");
    edit(&d, "force.csv", &|s| s.replacen("t,force", "t,load", 1));
    let e = err_of(&d);
    assert!(
        e.contains("force.csv:1") && e.contains("missing column 'force'"),
        "{e}"
    );
    // non-monotone time on data row 5 (line 6)
    let d = fresh("monotone");
    edit(&d, "force.csv", &|s| {
        let mut l: Vec<String> = s.lines().map(String::from).collect();
        l.swap(5, 6);
        l.join("\n")
    });
    let e = err_of(&d);
    assert!(
        e.contains("force.csv:7") && e.contains("not strictly increasing"),
        "{e}"
    );
    // NaN in markers row 3 (line 4)
    let d = fresh("nan");
    edit(&d, "markers.csv", &|s| {
        let mut l: Vec<String> = s.lines().map(String::from).collect();
        let mut cells: Vec<String> = l[3].split(',').map(String::from).collect();
        cells[2] = "NaN".into();
        l[3] = cells.join(",");
        l.join("\n")
    });
    let e = err_of(&d);
    assert!(
        e.contains("markers.csv:4") && e.contains("x_held") && e.contains("not a finite"),
        "{e}"
    );
    // marker outside the object (line 2)
    let d = fresh("outside");
    edit(&d, "markers.csv", &|s| {
        let mut l: Vec<String> = s.lines().map(String::from).collect();
        let mut cells: Vec<String> = l[1].split(',').map(String::from).collect();
        cells[0] = "0.5".into();
        l[1] = cells.join(",");
        l.join("\n")
    });
    let e = err_of(&d);
    assert!(
        e.contains("markers.csv:2") && e.contains("outside the object"),
        "{e}"
    );
    // displacement disagreeing with velocity * t_push
    let d = fresh("disp");
    edit(&d, "experiment.toml", &|s| {
        s.replace("displacement = 0.008", "displacement = 0.012")
    });
    let text = std::fs::read_to_string(d.join("experiment.toml")).unwrap();
    let line = text
        .lines()
        .position(|l| l.starts_with("displacement"))
        .unwrap()
        + 1;
    let e = err_of(&d);
    assert!(
        e.contains(&format!("experiment.toml:{line}"))
            && e.contains("disagrees with velocity * t_push"),
        "{e}"
    );
    // missing file
    let d = fresh("nofile");
    std::fs::remove_file(d.join("markers.csv")).unwrap();
    assert!(err_of(&d).contains("markers.csv"));
    // bad options
    assert!(estimate(
        &exp,
        &EstimateOptions {
            gamma_starts: vec![0.6],
            ..Default::default()
        }
    )
    .is_err());
}

#[test]
fn shipped_experiments_load_and_give_back_their_presets() {
    let presets = MaterialPresets::shipped();
    for (name, constraint) in [
        ("clay-red-08-sumc", Constraint::SumC),
        ("sweets-1-free", Constraint::None),
    ] {
        let exp = load_experiment(&Path::new("config/experiments").join(name)).unwrap();
        let r = estimate(
            &exp,
            &EstimateOptions {
                constraint,
                ..Default::default()
            },
        )
        .unwrap();
        check_params(&r.estimate, &presets.get(name).unwrap().params, 0.03, name);
    }
    let exp = load_experiment(Path::new("config/experiments/sweets-1-dual")).unwrap();
    let r = estimate(
        &exp,
        &EstimateOptions {
            dual: true,
            ..Default::default()
        },
    )
    .unwrap();
    // every parameter against the preset the experiment was made from (the
    // FE trial config/trials/sweets-1-dual.toml, see the README's
    // estimation section): γ, E1, E2 and c_load = c + α per branch (by
    // check_params). The final shape is one scalar, so only one combination
    // of the two c_unload = c − α is identifiable (module doc of
    // `estimate`): check that combination against the truth through the 1D
    // free recovery written in the test (Eq. 2.27 with the switch at
    // release, `common::free_recovery_1d`), not the fitter's own residual.
    let truth = presets.get("sweets-1-dual").unwrap().params;
    check_params(&r.estimate, &truth, 0.03, "sweets-1-dual");
    let pr = &exp.protocol;
    let rec = |m: &FiveElement| {
        common::free_recovery_1d(m, pr.velocity, pr.t_push, pr.t_hold, pr.t_recover)
    };
    let (want, got) = (rec(&truth), rec(&r.estimate.material()));
    println!(
        "sweets-1-dual: 1D residual after {} s with the estimate {:.4} mm, truth {:.4} mm",
        pr.t_recover,
        got * 1e3,
        want * 1e3
    );
    assert!(rel(got, want) < 0.005, "residual {got} vs {want}");
    // the α's make a difference: the loading-only set recovers far more
    let load_only = truth.loading_equivalent();
    assert!(rel(rec(&load_only), want) > 0.2);
}
