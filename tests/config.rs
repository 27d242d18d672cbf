//! Shipped configuration: defaults are what the docs say, every shipped
//! trial loads and runs, presets equal the thesis tables (the reading
//! guide's clean transcription, copied to tests/data/thesis-tables.md).

use rheograsp::fem::{MassLumping, ModelOptions, StrainMeasure};
use rheograsp::material::{MaterialPresets, PlaneMode};
use rheograsp::trial::config::{load_trial, IntegratorKind, IntegratorSettings, OutputConfig};
use rheograsp::trial::output::run_trial;
use std::path::Path;

#[test]
fn defaults_are_as_documented() {
    let i = IntegratorSettings::default();
    assert_eq!(i.name, IntegratorKind::Implicit);
    assert_eq!(i.dt, None);
    assert_eq!(i.dt_min, 1e-4);
    assert_eq!(i.omega, 2000.0);
    let o = OutputConfig::default();
    assert_eq!(o.sample_interval, 0.1);
    assert!(o.extra_instants.is_empty());
    let m = ModelOptions::default();
    assert_eq!(m.thickness, 0.01);
    assert_eq!(m.plane, PlaneMode::Strain);
    assert_eq!(m.strain, StrainMeasure::Cauchy);
    assert_eq!(m.mass, MassLumping::Lumped);
    assert_eq!(m.gravity, 0.0);
    assert!(m.validate().is_ok() && i.validate().is_ok());
    let bad = IntegratorSettings { omega: -1.0, ..i };
    assert_eq!(bad.validate().unwrap_err().0, "omega");
}

#[test]
fn every_shipped_trial_loads_and_runs() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/trials");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let t = load_trial(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            let run = run_trial(&t, |_| {}).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            let r = &run.result;
            assert!(
                r.peak_bottom_force > 0.0 && r.residual_top_center > 0.0,
                "{}",
                p.display()
            );
            assert!(r.residual_top_center < t.config.protocol.applied_displacement());
            n += 1;
        }
    }
    assert!(n >= 19, "only {n} shipped trials");
}

/// Rows `| name | v1 | v2 | ... |` of the table whose heading starts with `heading`.
fn guide_table(text: &str, heading: &str) -> Vec<(String, Vec<f64>)> {
    let mut rows = Vec::new();
    let mut inside = false;
    for line in text.lines() {
        if line.starts_with(heading) {
            inside = true;
            continue;
        }
        if inside {
            if line.starts_with('|') {
                let cells: Vec<&str> = line
                    .trim_matches('|')
                    .split('|')
                    .map(|c| c.trim())
                    .collect();
                let vals: Vec<f64> = cells[1..].iter().filter_map(|c| c.parse().ok()).collect();
                if vals.len() == cells.len() - 1 {
                    rows.push((cells[0].to_string(), vals));
                }
            } else if !rows.is_empty() && line.trim().is_empty() {
                break;
            }
        }
    }
    rows
}

#[test]
fn presets_equal_thesis_tables() {
    let tables = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/thesis-tables.md");
    let text =
        std::fs::read_to_string(&tables).unwrap_or_else(|e| panic!("{}: {e}", tables.display()));
    let p = MaterialPresets::shipped();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-4 * b.abs().max(1e-300);
    let t69 = guide_table(&text, "Table 6.9");
    assert_eq!(t69.len(), 10);
    for (obj, v) in &t69 {
        let name = format!("clay-{obj}-sumc");
        let m = p.get(&name).unwrap().params;
        assert!(
            close(m.gamma, v[0]) && close(m.E1, v[1]) && close(m.E2, v[2]) && close(m.c1, v[3]),
            "{name}"
        );
        assert!(close(m.c1 + m.c2 + m.c3, v[4]), "{name}: sum c");
        assert_eq!(m.c3, 100.0);
    }
    let t610 = guide_table(&text, "Table 6.10");
    assert_eq!(t610.len(), 9);
    for (obj, v) in &t610 {
        let m = p.get(&format!("clay-{obj}-free")).unwrap().params;
        assert!(
            close(m.gamma, v[0])
                && close(m.E1, v[1])
                && close(m.E2, v[2])
                && close(m.c1, v[3])
                && close(m.c2, v[4])
        );
    }
    let t611 = guide_table(&text, "Table 6.11");
    let t612 = guide_table(&text, "Table 6.12");
    let t613 = guide_table(&text, "Table 6.13");
    assert_eq!((t611.len(), t612.len(), t613.len()), (3, 3, 3));
    for k in 0..3 {
        let n = k + 1;
        let s = p.get(&format!("sweets-{n}-sumc")).unwrap().params;
        let v = &t611[k].1;
        assert!(
            close(s.gamma, v[0]) && close(s.E1, v[1]) && close(s.E2, v[2]) && close(s.c1, v[3])
        );
        assert!(close(s.c1 + s.c2 + s.c3, v[4]));
        let f = p.get(&format!("sweets-{n}-free")).unwrap().params;
        let v = &t612[k].1;
        assert!(
            close(f.gamma, v[0])
                && close(f.E1, v[1])
                && close(f.E2, v[2])
                && close(f.c1, v[3])
                && close(f.c2, v[4])
        );
        let d = p.get(&format!("sweets-{n}-dual")).unwrap().params;
        let v = &t613[k].1;
        assert!(
            close(d.gamma, f.gamma),
            "dual sets take gamma from Table 6.12"
        );
        assert!(close(d.E1, v[0]) && close(d.E2, v[1]) && close(d.c1, v[2]) && close(d.c2, v[3]));
        assert!(close(d.alpha1, v[4]) && close(d.alpha2, v[5]));
        assert!(d.validate().is_ok());
    }
}
