//! Regenerates the shipped example experiments in config/experiments/ with
//! the synth code and prints the estimates recorded in README-estimate.md:
//! `cargo test --test estimate_ship -- --ignored --nocapture`.

use rheograsp::estimate::experiment::{load_experiment, write_experiment};
use rheograsp::estimate::synth::{synthesize, SynthOptions};
use rheograsp::estimate::*;
use rheograsp::trial::config::load_trial;
use std::path::Path;

/// (experiment folder, trial, force noise N, marker noise m, seed)
pub const SHIPPED: [(&str, &str, f64, f64, u64); 3] = [
    ("clay-red-08-sumc", "clay-red-08-sumc", 0.005, 2e-5, 1),
    ("sweets-1-free", "sweets-1-free", 0.002, 2e-5, 2),
    ("sweets-1-dual", "sweets-1-dual", 0.002, 2e-5, 3),
];

#[test]
#[ignore]
fn regenerate_shipped_experiments() {
    for (name, trial, nf, nm, seed) in SHIPPED {
        let t = load_trial(Path::new(&format!("config/trials/{trial}.toml"))).unwrap();
        let exp = synthesize(
            &t,
            &SynthOptions {
                noise_force: nf,
                noise_markers: nm,
                seed,
                markers: [5, 5],
                force_interval: Some(1.0),
                name: Some(name.to_string()),
                ..Default::default()
            },
        )
        .unwrap();
        let dir = Path::new("config/experiments").join(name);
        write_experiment(&dir, &exp).unwrap();
        let exp = load_experiment(&dir).unwrap();
        println!("== {name} (true {:?})", t.material);
        for (label, opts) in [
            ("calc none", EstimateOptions::default()),
            (
                "calc sum-c",
                EstimateOptions {
                    constraint: Constraint::SumC,
                    ..Default::default()
                },
            ),
            (
                "sim none",
                EstimateOptions {
                    method: ForceMethod::Sim,
                    ..Default::default()
                },
            ),
            (
                "calc none dual",
                EstimateOptions {
                    dual: true,
                    ..Default::default()
                },
            ),
        ] {
            let r = estimate(&exp, &opts).unwrap();
            let e = r.estimate;
            println!(
                "{label}: gamma {:.4} E1 {:.4e} E2 {:.4e} c1 {:.4e} c2 {:.4e} a1 {:.4e} a2 {:.4e} sum_c {:.4e} | F obj {:.4e} N^2, force rms {:.3e} N, final top {:.4e} vs {:.4e} m | {:.3} s/start, {:.2} s total",
                e.gamma, e.E1, e.E2, e.c1, e.c2, e.alpha1, e.alpha2, e.sum_c,
                r.fit["force_objective"].as_f64().unwrap(), r.fit["force_rms"].as_f64().unwrap(),
                r.fit["top_residual_model"].as_f64().unwrap(), r.fit["top_residual_measured"].as_f64().unwrap(),
                r.steps["force_fit"]["wall_time_per_start"].as_f64().unwrap(), r.wall_time
            );
        }
    }
}
