//! The `rheograsp` binary: a trial's outputs, and clear errors (file and
//! field named, non-zero exit, no panic) on bad input.

use std::path::Path;
use std::process::Command;

mod common;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rheograsp"))
}

const GOOD: &str = r#"
name = "t"
[object]
width = 0.05
height = 0.05
thickness = 0.011
mass = 0.033
mesh = [3, 3]
[material]
preset = "sweets-2-free"
[protocol]
push = "top"
velocity = 0.001
displacement = 0.003
t_push = 3.0
t_hold = 2.0
t_recover = 1.0
[output]
sample_interval = 0.5
extra_instants = [4.0]
"#;

fn run_trial(dir: &Path, toml: &str) -> (i32, String, String) {
    let f = dir.join("trial.toml");
    std::fs::write(&f, toml).unwrap();
    let out = bin()
        .args([
            "trial",
            f.to_str().unwrap(),
            "--out",
            dir.join("out").to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn trial_writes_all_outputs_with_required_keys() {
    let d = tempfile::tempdir().unwrap();
    let (code, _, err) = run_trial(d.path(), GOOD);
    assert_eq!(code, 0, "{err}");
    let out = d.path().join("out");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for k in ["gamma", "E1", "E2", "c1", "c2", "c3", "alpha1", "alpha2"] {
        assert!(s["material"][k].is_number(), "material.{k}");
    }
    for k in ["width", "height", "thickness", "mass"] {
        assert!(s["object"][k].is_number(), "object.{k}");
    }
    for k in [
        "push_width",
        "velocity",
        "displacement",
        "t_push",
        "t_hold",
        "t_recover",
    ] {
        assert!(s["protocol"][k].is_number(), "protocol.{k}");
    }
    assert_eq!(s["protocol"]["push"], "top");
    assert_eq!(s["mesh"]["nodes"], 16);
    assert_eq!(s["mesh"]["elements"], 18);
    assert!(s["integrator"]["name"].is_string());
    for k in [
        "peak_bottom_force",
        "bottom_force_end_of_hold",
        "residual_top_center",
        "wall_time",
    ] {
        assert!(s["results"][k].is_number(), "results.{k}");
    }
    assert!((s["protocol"]["displacement"].as_f64().unwrap() - 0.003).abs() < 1e-12);
    let csv = std::fs::read_to_string(out.join("forces.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), "t,bottom_force,pusher_force");
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 13); // 0, 0.5, ..., 6.0
    assert!(rows.iter().all(|r| r.len() == 3));
    let peak = rows.iter().map(|r| r[1]).fold(0.0, f64::max);
    assert!((peak - s["results"]["peak_bottom_force"].as_f64().unwrap()).abs() < 0.05 * peak);
    let mesh: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("mesh.json")).unwrap()).unwrap();
    assert_eq!(mesh["nodes"].as_array().unwrap().len(), 16);
    assert_eq!(mesh["elements"].as_array().unwrap().len(), 18);
    assert_eq!(mesh["bottom"].as_array().unwrap().len(), 4);
    assert_eq!(mesh["top"].as_array().unwrap().len(), 4);
    let shapes: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("shapes.json")).unwrap()).unwrap();
    for k in ["initial", "held", "final", "t=4"] {
        assert_eq!(shapes[k]["positions"].as_array().unwrap().len(), 16, "{k}");
    }
    assert_eq!(shapes["held"]["t"], 5.0);
    // held shape: the pushed top is exactly velocity * t_push down
    let top_y: Vec<f64> = mesh["top"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| {
            shapes["held"]["positions"][i.as_u64().unwrap() as usize][1]
                .as_f64()
                .unwrap()
        })
        .collect();
    assert!(top_y.iter().all(|y| (y - (0.05 - 0.003)).abs() < 1e-9));
    for f in ["forces.svg", "shapes.svg"] {
        let svg = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(svg.starts_with("<svg") || svg.contains("<svg"), "{f}");
    }
}

/// Makes `dir` unwritable even for root while alive: `chattr +i` (the
/// immutable attribute stops creating, renaming and deleting entries for
/// every user, root included; needs ext2/3/4, xfs or btrfs), undone on drop.
/// Permission bits would not do: root ignores them.
struct Immutable(std::path::PathBuf);

impl Immutable {
    fn set(dir: &Path) -> Option<Self> {
        let ok = Command::new("chattr")
            .arg("+i")
            .arg(dir)
            .status()
            .is_ok_and(|s| s.success());
        ok.then(|| Immutable(dir.to_path_buf()))
    }
}

impl Drop for Immutable {
    fn drop(&mut self) {
        let _ = Command::new("chattr").arg("-i").arg(&self.0).status();
    }
}

/// Runs the trial with `out` read-only: under `chattr +i` if the file
/// system allows it, else inside a private mount namespace (`unshare -m`)
/// where `out` is bind-mounted onto itself read-only (EROFS also stops
/// root). None if neither is possible here.
fn run_trial_read_only(dir: &Path) -> Option<(i32, String)> {
    let out = dir.join("out");
    let trial = dir.join("trial.toml");
    let args = |c: &mut Command| {
        c.args([
            "trial",
            trial.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
    };
    let result = |o: std::process::Output| {
        (
            o.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    if let Some(_guard) = Immutable::set(&out) {
        let mut c = bin();
        args(&mut c);
        return Some(result(c.output().unwrap()));
    }
    let script = format!(
        "mount --bind '{o}' '{o}' && mount -o remount,bind,ro '{o}' && exec '{b}' trial '{t}' --out '{o}' --quiet",
        o = out.display(),
        b = env!("CARGO_BIN_EXE_rheograsp"),
        t = trial.display()
    );
    let o = Command::new("unshare")
        .args(["-m", "sh", "-c", &script])
        .output()
        .ok()?;
    let err = String::from_utf8_lossy(&o.stderr);
    if err.contains("mount:") || err.contains("unshare:") {
        return None;
    }
    Some(result(o))
}

/// A re-run into a read-only output folder (see [`run_trial_read_only`] for
/// how that is made to fail for root too) exits non-zero with an error
/// naming the output file and leaves every earlier output byte-for-byte
/// unchanged, with no temporary file left behind. Catches a writer that
/// truncates in place, leaves partial files, or reports success.
#[test]
fn rerun_into_read_only_folder_fails_cleanly_and_keeps_outputs() {
    let d = tempfile::tempdir().unwrap();
    let (code, _, err) = run_trial(d.path(), GOOD);
    assert_eq!(code, 0, "{err}");
    let out = d.path().join("out");
    // every file under out/ (shapes/*.vtu included), path and bytes
    fn snapshot(dir: &Path, v: &mut Vec<(String, Vec<u8>)>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                snapshot(&p, v);
            } else {
                v.push((p.display().to_string(), std::fs::read(&p).unwrap()));
            }
        }
        v.sort();
    }
    let snap = |dir: &Path| {
        let mut v = Vec::new();
        snapshot(dir, &mut v);
        v
    };
    let before = snap(&out);
    assert!(before.iter().any(|(n, _)| n.ends_with("/summary.json")));
    assert!(before.iter().any(|(n, _)| n.ends_with(".vtu")));
    // a different trial (other material): a successful write would change
    // the files
    std::fs::write(
        d.path().join("trial.toml"),
        GOOD.replace("sweets-2-free", "sweets-1-free"),
    )
    .unwrap();
    let Some((code, err)) = run_trial_read_only(d.path()) else {
        assert!(
            std::env::var("CI").is_err(),
            "CI: neither chattr +i nor a read-only bind mount works here"
        );
        eprintln!("skipped: cannot make a folder read-only for root here");
        return;
    };
    assert_ne!(code, 0, "the re-run should fail: {err}");
    assert!(!err.contains("panicked"), "{err}");
    // the first file written is summary.json: the error names it
    assert!(
        err.contains(out.join("summary.json").to_str().unwrap()),
        "error does not name the output file: {err}"
    );
    let after = snap(&out);
    assert_eq!(
        before.iter().map(|x| &x.0).collect::<Vec<_>>(),
        after.iter().map(|x| &x.0).collect::<Vec<_>>(),
        "files added or removed"
    );
    assert!(before == after, "an output file changed");
}

fn expect_error(toml: &str, needles: &[&str]) {
    let d = tempfile::tempdir().unwrap();
    let (code, _, err) = run_trial(d.path(), toml);
    assert_ne!(code, 0, "should fail: {toml}");
    assert!(!err.contains("panicked"), "panic: {err}");
    assert!(
        err.contains("trial.toml"),
        "error does not name the file: {err}"
    );
    for n in needles {
        assert!(err.contains(n), "error lacks '{n}': {err}");
    }
    assert!(!d.path().join("out/summary.json").exists());
}

#[test]
fn negative_modulus_is_rejected() {
    let t = GOOD.replace(
        "preset = \"sweets-2-free\"",
        "gamma = 0.3\nE1 = -1.0\nE2 = 1e4\nc1 = 1e6\nc2 = 1e5\nc3 = 100",
    );
    expect_error(&t, &["E1", "> 0"]);
}

#[test]
fn poisson_ratio_at_or_above_half_is_rejected() {
    let t = GOOD.replace(
        "preset = \"sweets-2-free\"",
        "gamma = 0.5\nE1 = 1e4\nE2 = 1e4\nc1 = 1e6\nc2 = 1e5\nc3 = 100",
    );
    expect_error(&t, &["gamma", "0.5"]);
}

#[test]
fn missing_field_is_named() {
    expect_error(&GOOD.replace("mass = 0.033\n", ""), &["mass"]);
    expect_error(&GOOD.replace("velocity = 0.001\n", ""), &["velocity"]);
}

#[test]
fn unknown_preset_is_named() {
    expect_error(
        &GOOD.replace("sweets-2-free", "no-such-thing"),
        &["no-such-thing", "sweets-1-dual"],
    );
}

#[test]
fn malformed_toml_names_line() {
    expect_error(&GOOD.replace("width = 0.05", "width = = 0.05"), &["line"]);
}

#[test]
fn inconsistent_displacement_is_rejected() {
    expect_error(
        &GOOD.replace("displacement = 0.003", "displacement = 0.006"),
        &["displacement", "velocity * t_push"],
    );
}

#[test]
fn inverted_element_in_mesh_file_is_rejected() {
    let d = tempfile::tempdir().unwrap();
    // two triangles of a unit square, the second one clockwise
    std::fs::write(
        d.path().join("m.json"),
        r#"{"nodes": [[0,0],[0.05,0],[0.05,0.05],[0,0.05]], "elements": [[0,1,2],[0,2,3],[0,3,2]]}"#,
    )
    .unwrap();
    let t = GOOD.replace("mesh = [3, 3]", "shape = \"mesh\"\nmesh_file = \"m.json\"");
    let (code, _, err) = run_trial(d.path(), &t);
    assert_ne!(code, 0);
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("m.json") && err.contains("element 2") && err.contains("inverted"),
        "{err}"
    );
}

#[test]
fn mesh_file_round_trip_reproduces_the_rectangle_trial() {
    let d = tempfile::tempdir().unwrap();
    let (code, _, err) = run_trial(d.path(), GOOD);
    assert_eq!(code, 0, "{err}");
    let a: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("out/summary.json")).unwrap())
            .unwrap();
    std::fs::copy(d.path().join("out/mesh.json"), d.path().join("m.json")).unwrap();
    let t = GOOD.replace("mesh = [3, 3]", "shape = \"mesh\"\nmesh_file = \"m.json\"");
    let (code, _, err) = run_trial(d.path(), &t);
    assert_eq!(code, 0, "{err}");
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("out/summary.json")).unwrap())
            .unwrap();
    let pa = a["results"]["peak_bottom_force"].as_f64().unwrap();
    let pb = b["results"]["peak_bottom_force"].as_f64().unwrap();
    assert!((pa - pb).abs() < 1e-9 * pa, "{pa} vs {pb}");
}

#[test]
fn polygon_object_runs() {
    let t = GOOD
        .replace(
            "mesh = [3, 3]",
            "shape = \"polygon\"\noutline = [[0,0],[0.05,0],[0.05,0.03],[0.025,0.05],[0,0.03]]",
        )
        .replace("width = 0.05\nheight = 0.05\n", "");
    let d = tempfile::tempdir().unwrap();
    let (code, _, err) = run_trial(d.path(), &t);
    assert_eq!(code, 0, "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("out/summary.json")).unwrap())
            .unwrap();
    // figure: F(t_p) = k(γ) σ₁(t_p) (Eqs. 5.4, 5.5) on the mesh the trial
    // wrote, k from the thesis's M_γ and a dense quasi-static solve here
    let mesh = rheograsp::trial::load_mesh_file(&d.path().join("out/mesh.json")).unwrap();
    let mat = rheograsp::material::MaterialPresets::shipped()
        .get("sweets-2-free")
        .unwrap()
        .params;
    let area = mesh.measure();
    let model = rheograsp::fem::FeModel::new(
        mesh,
        vec![mat],
        vec![0.033 / (area * 0.011)],
        rheograsp::fem::ModelOptions {
            thickness: 0.011,
            ..Default::default()
        },
    )
    .unwrap();
    let m = common::thesis_m_gamma(&model, mat.gamma, 0.011);
    let (k, _) = common::quasi_static_field(&model, &m, model.mesh.node_set("top"));
    let calc = k * common::sigma_1d(&mat, 0.001, 3.0, 3.0);
    let peak = s["results"]["peak_bottom_force"].as_f64().unwrap();
    println!("polygon: peak {peak:.5} N, k σ₁(t_p) = {calc:.5} N");
    assert!(
        (peak - calc).abs() < 0.01 * calc,
        "peak {peak} vs k σ₁ {calc}"
    );
    let self_intersecting = GOOD.replace(
        "mesh = [3, 3]",
        "shape = \"polygon\"\noutline = [[0,0],[0.05,0.05],[0.05,0],[0,0.05]]",
    );
    expect_error(&self_intersecting, &["outline", "edge"]);
}

#[test]
fn materials_lists_every_table() {
    let out = bin().arg("materials").output().unwrap();
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    // Tables 6.9 (9 + average), 6.10 (9), 6.11-6.13 (3 each)
    assert_eq!(s.lines().count() - 1, 10 + 9 + 9);
    for n in [
        "clay-red-08-sumc",
        "clay-yellow-10-free",
        "clay-average-sumc",
        "sweets-3-dual",
        "sweets-2-sumc",
    ] {
        assert!(s.contains(n), "{n}");
    }
}

/// `synth` (an FE protocol run of the shipped sweets-2-free trial, Table
/// 6.12: 28.87 s push, 182 s hold, 40 s recovery) then `estimate` (calc
/// method, quasi-static closed forms) gives back every parameter. The
/// protocol must be long enough for the slow branch (τ1 = c1/E1 ≈ 1250 s)
/// to relax visibly: on a 5 s trial c1 is unidentifiable (the fit ran to
/// its 1e13 Pa·s bound with the other parameters still near the truth).
#[test]
fn synth_then_estimate_recovers_the_preset() {
    let d = tempfile::tempdir().unwrap();
    let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/trials/sweets-2-free.toml");
    let exp = d.path().join("exp");
    let out = bin()
        .args([
            "synth",
            f.to_str().unwrap(),
            "--out",
            exp.to_str().unwrap(),
            "--seed",
            "7",
            "--markers",
            "4x4",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let est = d.path().join("est");
    let out = bin()
        .args([
            "estimate",
            exp.to_str().unwrap(),
            "--out",
            est.to_str().unwrap(),
            "--name",
            "mine",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(est.join("report.json")).unwrap()).unwrap();
    let truth = rheograsp::material::MaterialPresets::shipped()
        .get("sweets-2-free")
        .unwrap()
        .params;
    // every parameter against the truth, canonical branch order (slow
    // branch first); the experiment is an FE protocol run (implicit
    // dynamics, exponential branch update) that the calc method fits with
    // the quasi-static closed forms
    let g = report["estimate"]["gamma"].as_f64().unwrap();
    assert!((g - truth.gamma).abs() < 0.005, "gamma {g}");
    let canon = |p: [f64; 4]| rheograsp::estimate::canonical(p, None).0;
    let est_json = &report["estimate"];
    let get = |k: &str| {
        est_json[k]
            .as_f64()
            .unwrap_or_else(|| panic!("estimate.{k}: {est_json}"))
    };
    let e = canon([
        get("E1"),
        get("E2"),
        get("c1") + est_json["alpha1"].as_f64().unwrap_or(0.0),
        get("c2") + est_json["alpha2"].as_f64().unwrap_or(0.0),
    ]);
    let t = canon([truth.E1, truth.E2, truth.c1, truth.c2]);
    for (k, name) in ["E1", "E2", "c1", "c2"].iter().enumerate() {
        let rel = ((e[k] - t[k]) / t[k]).abs();
        println!(
            "{name}: {:.4e} vs true {:.4e} ({:.2} %)",
            e[k],
            t[k],
            100.0 * rel
        );
        assert!(rel < 0.005, "{name} = {} vs true {}", e[k], t[k]);
    }
    // the written preset runs as a trial material
    let t = GOOD.replace("preset = \"sweets-2-free\"", "file = \"est/mine.toml\"");
    let (code, _, err) = run_trial(d.path(), &t);
    assert_eq!(code, 0, "{err}");
    // a broken experiment: a missing column is named with its file
    std::fs::write(exp.join("force.csv"), "t,f\n0,0\n").unwrap();
    let out = bin()
        .args([
            "estimate",
            exp.to_str().unwrap(),
            "--out",
            est.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("force.csv") && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn three_d_trial_and_study_run() {
    let d = tempfile::tempdir().unwrap();
    let t = GOOD
        .replace(
            "[object]\n",
            "[object]\ndimension = 3\nshape = \"box\"\nstrain = \"corotational\"\n",
        )
        .replace("mesh = [3, 3]", "mesh = [2, 1, 2]");
    let (code, _, err) = run_trial(d.path(), &t);
    assert_eq!(code, 0, "{err}");
    let out = d.path().join("out");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["dimension"], 3);
    assert_eq!(s["strain"], "corotational");
    assert!((s["object"]["thickness"].as_f64().unwrap() - 0.011).abs() < 1e-12);
    let mesh: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("mesh.json")).unwrap()).unwrap();
    assert_eq!(mesh["nodes"].as_array().unwrap().len(), 3 * 2 * 3);
    assert_eq!(mesh["nodes"][0].as_array().unwrap().len(), 3);
    assert_eq!(mesh["elements"].as_array().unwrap().len(), 4 * 6);
    assert_eq!(mesh["elements"][0].as_array().unwrap().len(), 4);
    let pvd = std::fs::read_to_string(out.join("shapes.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 4); // initial, t=4, held, final
    let vtu = std::fs::read_to_string(out.join("shapes/held.vtu")).unwrap();
    assert!(
        vtu.contains("NumberOfPoints=\"18\"") && vtu.contains("NumberOfCells=\"24\""),
        "{vtu}"
    );
    // a 2D-only shape in a 3D trial is named
    expect_error(
        &t.replace("shape = \"box\"", "shape = \"rectangle\""),
        &["object.shape"],
    );
    expect_error(
        &t.replace("mesh = [2, 1, 2]", "mesh = [2, 2]"),
        &["object.mesh", "3 divisions"],
    );

    let study = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/trials3d/sweep-force.toml");
    let out = bin()
        .args([
            "study",
            study.to_str().unwrap(),
            "--out",
            d.path().join("study").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(d.path().join("study/sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 4);
}

/// Printing into a pipe whose reader has gone (`rheograsp trial ... | head
/// -1`) ends the process quietly instead of panicking in `println!`, and the
/// outputs are there (caught: without resetting SIGPIPE the child's stderr
/// holds "failed printing to stdout" and a panic).
#[test]
fn a_closed_stdout_pipe_is_not_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("t.toml");
    std::fs::write(&file, GOOD).unwrap();
    let mut child = bin()
        .args(["trial", "--quiet", "--out"])
        .arg(d.path().join("out"))
        .arg(&file)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // close the read end before the child writes
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    // killed by SIGPIPE (the Unix filter's way) or a clean exit
    assert!(
        out.status.signal() == Some(13) || out.status.success(),
        "{:?}: {stderr}",
        out.status
    );
    assert!(d.path().join("out/summary.json").is_file());
}
