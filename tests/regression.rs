//! Regression record of every shipped trial, scene and study.
//!
//! `tests/reference/regression/*.json` were written by the code as it was
//! before the drivers were rebuilt on `World` (commit "regression record"):
//! key figures (peak forces, residuals, onset/loss/κ-switch times, final
//! areas/volumes) and a sample of the force series and of the final node
//! positions. This test reruns every case through the public entry points
//! (`run_trial`, `run_trial_3d`, `run_scene_file`, `run_scene3d_file`,
//! `run_study_file`) and asserts agreement within 1e-9 relative: each number
//! `a` is compared with its recorded value `b` as
//! |a − b| ≤ 1e-9 · max(|b|, scale), where `scale` is the largest magnitude
//! in the same recorded series (so that a force sample that is 1e-17 N at
//! rest is not compared to 1e-9 of itself). Integers (steps, counts) and
//! event times must match exactly up to the same tolerance. The largest
//! penetration depth and interface gap are zero up to rounding (~1e-17 m)
//! in the shipped scenes; they are compared on a 1e-3 m scale, i.e. to
//! 1e-12 m absolute (the 3D box push's 2.5e-17 m became 2.8e-17 m when the
//! contact rows moved into the World: rounding, not a change).
//!
//! The three 3D slab trials of `config/trials3d/sweets-1-dual-3d*.toml`
//! (5,184 tetrahedra, 252 s simulated) are the slowest; they are recorded
//! with a cheaper sampling: a coarser mesh [6, 2, 9] and a 20 s hold instead
//! of 182.06 s, with everything else as shipped.
//!
//! Nonlinear studies (push-and-roll with co-rotational and Green strain, the
//! Fig. 3.4/3.5 sweeps) are compared within 1e-6 relative instead: their
//! Newton iteration stops at a residual tolerance (`NewtonOptions`), and the
//! modified Newton of the implicit solver (tangent reused across iterations
//! and steps) stops at a different iterate inside that tolerance than the
//! full Newton that wrote the record. Measured: 1.2e-8 relative on the
//! co-rotational roll angle, up to 3.6e-7 on the force sweep's residual
//! dents (a small remainder of large displacements); see the README's
//! regression paragraph.
//! Every linear run (Cauchy strain) and every 3D trial still agrees to 1e-9.
//!
//! To rewrite the record (only when a difference is understood and
//! explained in the README): `REGRESSION_RECORD=1 cargo test --test regression`.

use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn record_dir() -> PathBuf {
    root().join("tests/reference/regression")
}

fn files(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

/// Every `n`-th element of `v` plus the last one.
fn every<T: Clone>(v: &[T], count: usize) -> Vec<T> {
    if v.is_empty() {
        return Vec::new();
    }
    let step = (v.len() / count.max(1)).max(1);
    let mut out: Vec<T> = v.iter().step_by(step).cloned().collect();
    if !(v.len() - 1).is_multiple_of(step) {
        out.push(v[v.len() - 1].clone());
    }
    out
}

fn is_study(path: &Path) -> bool {
    let text = std::fs::read_to_string(path).unwrap();
    let v: toml::Table = toml::from_str(&text).unwrap();
    v.get("scene")
        .and_then(|s| s.get("kind"))
        .is_some_and(|k| k.is_str())
}

fn slow_3d_trial(path: &Path) -> bool {
    path.file_name()
        .unwrap()
        .to_string_lossy()
        .starts_with("sweets-1-dual-3d")
}

/// Times, bottom and pusher forces, steps, peak force, force at the end of
/// the hold, residual, final positions and final measure of a trial run.
#[allow(clippy::type_complexity)]
fn trial_figures<const D: usize>(
    run: &rheograsp::trial::output::TrialRun<D>,
) -> (
    Vec<f64>,
    Vec<f64>,
    Vec<f64>,
    usize,
    f64,
    f64,
    f64,
    Vec<Vec<f64>>,
    f64,
) {
    let r = &run.result;
    let fin = &r.shapes.last().unwrap().2;
    let pos: Vec<Vec<f64>> = fin.iter().map(|p| p.as_slice().to_vec()).collect();
    (
        r.t.clone(),
        r.bottom_force.clone(),
        r.pusher_force.clone(),
        r.steps,
        r.peak_bottom_force,
        r.bottom_force_end_of_hold,
        r.residual_top_center,
        pos,
        run.model.deformed_measure(&r.final_state.u),
    )
}

fn trial_record(path: &Path) -> Value {
    let mut trial = rheograsp::trial::load_trial(path).unwrap();
    let cheap = slow_3d_trial(path);
    if cheap {
        trial.config.object.mesh = Some(vec![6, 2, 9]);
        trial.config.protocol.t_hold = 20.0;
        trial.config.protocol.displacement = None;
    }
    let (t, fb, fp, steps, peak, hold, resid, final_pos, measure) =
        if trial.config.object.dimension == 3 {
            trial_figures(&rheograsp::trial::output::run_trial_3d(&trial, |_| {}).unwrap())
        } else {
            trial_figures(&rheograsp::trial::output::run_trial(&trial, |_| {}).unwrap())
        };
    json!({
        "kind": "trial",
        "cheaper_sampling": cheap,
        "steps": steps,
        "peak_bottom_force": peak,
        "bottom_force_end_of_hold": hold,
        "residual_top_center": resid,
        "final_measure": measure,
        "samples": t.len(),
        "t": every(&t, 40),
        "bottom_force": every(&fb, 40),
        "pusher_force": every(&fp, 40),
        "final_positions": every(&final_pos, 30),
    })
}

fn scene2d_record(path: &Path) -> Value {
    let run = rheograsp::scene::run_scene_file(path).unwrap();
    let r = &run.result;
    let fin = &r.snapshots.last().unwrap().positions;
    let fi: Vec<Vec<f64>> = r
        .instrument_forces
        .iter()
        .map(|row| row.iter().flatten().copied().collect())
        .collect();
    let counts: Vec<Vec<usize>> = r.contact_counts.clone();
    json!({
        "kind": "scene2d",
        "steps": r.steps,
        "onset": r.onset,
        "loss": r.loss,
        "kappa_switch": r.kappa_switch,
        "kappa_switches": r.kappa_switches,
        "events": r.events.len(),
        "remeshes": r.remeshes.iter().map(|e| json!([e.t, e.inserted, e.nodes_before, e.nodes_after])).collect::<Vec<_>>(),
        "max_penetration": r.max_penetration,
        "max_interface_gap": r.max_interface_gap,
        "peak_bottom_force": r.bottom_force.iter().copied().fold(0.0, f64::max),
        "final_measure": r.final_model.deformed_measure(&r.final_state.u),
        "samples": r.t.len(),
        "t": every(&r.t, 40),
        "bottom_force": every(&r.bottom_force, 40),
        "instrument_forces": every(&fi, 40),
        "contact_counts": every(&counts, 40),
        "final_positions": every(fin, 30),
    })
}

fn scene3d_record(path: &Path) -> Value {
    let run = rheograsp::scene::run3d::run_scene3d_file(path).unwrap();
    let r = &run.result;
    let fin: Vec<Vec<f64>> = r
        .snapshots
        .last()
        .unwrap()
        .positions
        .iter()
        .map(|p| p.as_slice().to_vec())
        .collect();
    let fi: Vec<Vec<f64>> = r
        .instrument_forces
        .iter()
        .map(|row| row.iter().flatten().copied().collect())
        .collect();
    json!({
        "kind": "scene3d",
        "steps": r.steps,
        "onset": r.onset,
        "loss": r.loss,
        "kappa_switch": r.kappa_switch,
        "kappa_switches": r.kappa_switches,
        "events": r.events.len(),
        "max_penetration": r.max_penetration,
        "peak_bottom_force": r.bottom_force.iter().copied().fold(0.0, f64::max),
        "final_measure": run.setup.model.deformed_measure(&r.final_state.u),
        "samples": r.t.len(),
        "t": every(&r.t, 40),
        "bottom_force": every(&r.bottom_force, 40),
        "instrument_forces": every(&fi, 40),
        "contact_counts": every(&r.contact_counts, 40),
        "final_positions": every(&fin, 30),
    })
}

fn study_record(path: &Path) -> Value {
    let dir = tempfile::tempdir().unwrap();
    let (summary, _) = rheograsp::trial::study::run_study_file(path, dir.path()).unwrap();
    let mut s = summary;
    // strip what is not a result
    if let Some(o) = s.as_object_mut() {
        for k in ["description", "name", "material", "kinematic_contact"] {
            o.remove(k);
        }
    }
    let hist = dir.path().join("history.csv");
    let history: Vec<Vec<f64>> = if hist.exists() {
        std::fs::read_to_string(&hist)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect())
            .collect()
    } else {
        Vec::new()
    };
    json!({
        "kind": "study",
        "summary": s,
        "history": every(&history, 40),
    })
}

fn case_list() -> Vec<(String, PathBuf)> {
    let mut cases = Vec::new();
    for p in files("config/trials") {
        cases.push((format!("trial-{}", stem(&p)), p));
    }
    for p in files("config/trials3d") {
        if is_study(&p) {
            cases.push((format!("study-{}", stem(&p)), p));
        } else {
            cases.push((format!("trial3d-{}", stem(&p)), p));
        }
    }
    for p in files("config/scenes") {
        cases.push((format!("scene-{}", stem(&p)), p));
    }
    for p in files("config/scenes3d") {
        cases.push((format!("scene3d-{}", stem(&p)), p));
    }
    cases
}

fn stem(p: &Path) -> String {
    p.file_stem().unwrap().to_string_lossy().to_string()
}

fn record(name: &str, path: &Path) -> Value {
    if name.starts_with("trial") {
        trial_record(path)
    } else if name.starts_with("study") {
        study_record(path)
    } else if name.starts_with("scene3d") {
        scene3d_record(path)
    } else {
        scene2d_record(path)
    }
}

/// Largest magnitude of any number in `v`.
fn scale(v: &Value) -> f64 {
    match v {
        Value::Number(n) => n.as_f64().unwrap_or(0.0).abs(),
        Value::Array(a) => a.iter().map(scale).fold(0.0, f64::max),
        Value::Object(o) => o.values().map(scale).fold(0.0, f64::max),
        _ => 0.0,
    }
}

/// Compares `got` with `want`, pushing each disagreement into `diffs`.
fn compare(
    path: &str,
    got: &Value,
    want: &Value,
    series_scale: f64,
    rel: f64,
    diffs: &mut Vec<String>,
) {
    match (got, want) {
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            let tol = rel * b.abs().max(series_scale);
            if (a - b).abs() > tol {
                diffs.push(format!("{path}: got {a:e}, recorded {b:e}"));
            }
        }
        (Value::Array(a), Value::Array(b)) => {
            if a.len() != b.len() {
                diffs.push(format!(
                    "{path}: length {} vs recorded {}",
                    a.len(),
                    b.len()
                ));
                return;
            }
            let s = series_scale.max(scale(want));
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                compare(&format!("{path}[{i}]"), x, y, s, rel, diffs);
            }
        }
        (Value::Object(a), Value::Object(b)) => {
            for (k, y) in b {
                // depths and gaps that are zero up to rounding (1e-17 m):
                // compared on a 1e-12 m scale
                let floor = if k == "max_penetration" || k == "max_interface_gap" {
                    1e-3
                } else {
                    0.0
                };
                match a.get(k) {
                    Some(x) => compare(&format!("{path}.{k}"), x, y, floor, rel, diffs),
                    None => diffs.push(format!("{path}.{k}: missing")),
                }
            }
        }
        (a, b) => {
            if a != b {
                diffs.push(format!("{path}: got {a}, recorded {b}"));
            }
        }
    }
}

/// Relative tolerance of a case: 1e-9, or 1e-6 for the nonlinear studies
/// whose Newton iteration stops inside its tolerance (module docs).
fn tolerance(name: &str) -> f64 {
    let newton_study = name.starts_with("study-")
        && (name.contains("corotational") || name.contains("green") || name.contains("sweep"));
    if newton_study {
        1e-6
    } else {
        1e-9
    }
}

#[test]
fn shipped_runs_agree_with_the_regression_record() {
    let writing = std::env::var("REGRESSION_RECORD").is_ok_and(|v| v == "1");
    let dir = record_dir();
    if writing {
        std::fs::create_dir_all(&dir).unwrap();
    }
    let only = std::env::var("REGRESSION_ONLY").ok();
    let mut failures = Vec::new();
    let cases = case_list();
    assert!(
        cases.len() >= 40,
        "expected every shipped file, got {}",
        cases.len()
    );
    for (name, path) in &cases {
        if only.as_ref().is_some_and(|o| !name.contains(o.as_str())) {
            continue;
        }
        let t0 = std::time::Instant::now();
        let got = record(name, path);
        let file = dir.join(format!("{name}.json"));
        if writing {
            let text = serde_json::to_string_pretty(&got).unwrap();
            std::fs::write(&file, text + "\n").unwrap();
            println!("recorded {name} in {:.2} s", t0.elapsed().as_secs_f64());
            continue;
        }
        let want: Value = serde_json::from_str(
            &std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display())),
        )
        .unwrap();
        let mut diffs = Vec::new();
        compare(name, &got, &want, 0.0, tolerance(name), &mut diffs);
        println!(
            "{name}: {} ({:.2} s)",
            if diffs.is_empty() { "ok" } else { "DIFFERS" },
            t0.elapsed().as_secs_f64()
        );
        if !diffs.is_empty() {
            for d in diffs.iter().take(8) {
                println!("  {d}");
            }
            failures.push(format!(
                "{name}: {} differences, first: {}",
                diffs.len(),
                diffs[0]
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "regression failures:\n{}",
        failures.join("\n")
    );
}
