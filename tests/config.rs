//! Shipped configuration: defaults are what the docs say, every shipped
//! trial loads and runs, presets equal the thesis tables (the reading
//! guide's clean transcription, copied to tests/data/thesis-tables.md).

use rheograsp::fem::{MassLumping, ModelOptions, StrainMeasure};
use rheograsp::material::{MaterialPresets, PlaneMode};
use rheograsp::trial::config::{load_trial, IntegratorKind, IntegratorSettings, OutputConfig};
use rheograsp::trial::output::run_trial;
use std::path::Path;

mod common;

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

/// Every shipped trial loads, runs, and gives the calculation-based figures
/// of the thesis, computed here: the peak bottom force is k(γ)·σ₁(t_p)
/// (Eqs. 5.4, 5.5; k from the thesis's M_γ and a dense quasi-static solve
/// with the trial's pushed nodes, whole top or centred segment) and the
/// residual dent of the top centre is the 1D free recovery after
/// t_recover (Eq. 2.27 / 5.2 with the κ switch at release,
/// `common::free_recovery_1d`): for a uniform object with one γ the FE
/// field separates into the unit field times the 1D history (agreement
/// ≤ 1.3e-4 on all 19). Catches a shipped trial whose material, protocol or
/// step settings drift from the closed forms by more than 0.1 % (a wrong
/// release-time κ or branch viscosity moves the residual by far more; c3
/// is too small to show here, see tests/mesh_convergence_2d.rs).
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
            let pr = &t.config.protocol;
            let mat = t.material;
            assert_eq!(t.model_options.plane, PlaneMode::Strain);
            assert_eq!(t.model_options.gravity, 0.0);
            let m = common::thesis_m_gamma(&run.model, mat.gamma, t.model_options.thickness);
            let (k, _) = common::quasi_static_field(&run.model, &m, &r.pushed_nodes);
            let peak_calc = k * common::sigma_1d(&mat, pr.velocity, pr.t_push, pr.t_push);
            let res_calc =
                common::free_recovery_1d(&mat, pr.velocity, pr.t_push, pr.t_hold, pr.t_recover);
            println!(
                "{:<28} peak {:.4} N (k σ₁ {:.4}), residual {:.4} mm (1D {:.4})",
                p.file_name().unwrap().to_string_lossy(),
                r.peak_bottom_force,
                peak_calc,
                r.residual_top_center * 1e3,
                res_calc * 1e3
            );
            assert!(
                (r.peak_bottom_force - peak_calc).abs() < 1e-3 * peak_calc,
                "{}: peak {} vs k σ₁(t_p) {peak_calc}",
                p.display(),
                r.peak_bottom_force
            );
            assert!(
                (r.residual_top_center - res_calc).abs() < 1e-3 * res_calc,
                "{}: residual {} vs 1D recovery {res_calc}",
                p.display(),
                r.residual_top_center
            );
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

/// Gmsh MSH 4.1 ASCII of a triangle mesh: one surface entity, no physical
/// groups, node tags in reverse order (tag = N − index), so the reader must
/// map tags rather than rely on file order.
fn write_msh41(path: &Path, mesh: &rheograsp::mesh::Mesh<2>) {
    let n = mesh.n_nodes();
    let ne = mesh.n_elements();
    let (lo, hi) = mesh.bounding_box();
    let mut s = String::from("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Entities\n0 0 1 0\n");
    s += &format!(
        "1 {} {} 0 {} {} 0 0 0\n$EndEntities\n",
        lo[0], lo[1], hi[0], hi[1]
    );
    s += &format!("$Nodes\n1 {n} 1 {n}\n2 1 0 {n}\n");
    for i in 0..n {
        s += &format!("{}\n", n - i);
    }
    for p in &mesh.nodes {
        s += &format!("{:.17e} {:.17e} 0\n", p[0], p[1]);
    }
    s += &format!("$EndNodes\n$Elements\n1 {ne} 1 {ne}\n2 1 2 {ne}\n");
    for (k, e) in mesh.element_iter().enumerate() {
        s += &format!("{} {} {} {}\n", k + 1, n - e[0], n - e[1], n - e[2]);
    }
    s += "$EndElements\n";
    std::fs::write(path, s).unwrap();
}

/// Trials on mesh files: the same 4 × 3 rectangle given in memory
/// (`shape = "rectangle"`), as a Gmsh `.msh` without "bottom"/"top" groups
/// and as a `mesh.json` without `bottom`/`top` (both take the documented
/// fallback: the nodes at the lowest / highest y) must give the same run to
/// round-off, and the peak equals k(γ)·σ₁(t_p) from the thesis's M_γ
/// computed in the test. Catches a missing fallback (the `.msh` path had
/// none: the trial failed with "no 'bottom' nodes"), a tag/order mix-up in
/// the reader, or a wrong density from the imported area.
#[test]
fn trials_on_msh_and_mesh_json_match_the_mesh_built_in_memory() {
    use rheograsp::mesh::structured::{rectangle, DiagonalPattern};
    let d = tempfile::tempdir().unwrap();
    let (w, h, nx, ny) = (0.05, 0.04, 4, 3);
    let mesh = rectangle(w, h, nx, ny, DiagonalPattern::Symmetric).unwrap();
    write_msh41(&d.path().join("rect.msh"), &mesh);
    let json = serde_json::json!({
        "nodes": mesh.nodes.iter().map(|p| [p[0], p[1]]).collect::<Vec<_>>(),
        "elements": mesh.element_iter().map(|e| e.to_vec()).collect::<Vec<_>>(),
    });
    std::fs::write(d.path().join("rect.json"), json.to_string()).unwrap();
    let text = |object: &str| {
        format!(
            r#"
name = "mesh-file"
[object]
{object}
width = {w}
height = {h}
thickness = 0.01
mass = 0.024
[material]
preset = "sweets-1-dual"
[protocol]
push = "top"
velocity = 0.001
t_push = 3.0
t_hold = 2.0
t_recover = 2.0
[output]
sample_interval = 0.5
"#
        )
    };
    let run = |name: &str, object: &str| {
        let f = d.path().join(name);
        std::fs::write(&f, text(object)).unwrap();
        let t = load_trial(&f).unwrap_or_else(|e| panic!("{name}: {e}"));
        run_trial(&t, |_| {}).unwrap_or_else(|e| panic!("{name}: {e}"))
    };
    let a = run("rect.toml", &format!("mesh = [{nx}, {ny}]"));
    let b = run("msh.toml", "shape = \"mesh\"\nmesh_file = \"rect.msh\"");
    let c = run("json.toml", "shape = \"mesh\"\nmesh_file = \"rect.json\"");
    let peak = a.result.peak_bottom_force;
    for (what, r) in [("msh", &b), ("mesh.json", &c)] {
        assert_eq!(
            r.result.bottom_nodes.len(),
            nx + 1,
            "{what}: bottom fallback"
        );
        assert_eq!(r.result.pushed_nodes.len(), nx + 1, "{what}: top fallback");
        assert!(
            (r.model.total_mass() - 0.024).abs() < 1e-12,
            "{what}: mass {}",
            r.model.total_mass()
        );
        assert_eq!(r.result.bottom_force.len(), a.result.bottom_force.len());
        for (x, y) in r.result.bottom_force.iter().zip(&a.result.bottom_force) {
            assert!((x - y).abs() < 1e-9 * peak, "{what}: force {x} vs {y}");
        }
        let dr = (r.result.residual_top_center - a.result.residual_top_center).abs();
        assert!(dr < 1e-9 * a.result.residual_top_center, "{what}: residual");
    }
    // an absolute figure for all three: F(t_p) = k(γ) σ₁(t_p) (Eqs. 5.4, 5.5)
    let mat = a.model.materials[0];
    let m = common::thesis_m_gamma(&a.model, mat.gamma, 0.01);
    let (k, _) = common::quasi_static_field(&a.model, &m, a.model.mesh.node_set("top"));
    let calc = k * common::sigma_1d(&mat, 0.001, 3.0, 3.0);
    println!("peak {peak:.6} N, k σ₁(t_p) = {calc:.6} N");
    assert!((peak - calc).abs() < 1e-3 * calc, "peak {peak} vs {calc}");
}

/// `[scene]` is one table for 2D and 3D scenes: the defaults are the ones
/// its field docs give (written out here from the docs), a file with only
/// `duration` parses to them, ranges are checked, and a 3D scene that sets
/// a 2D-only field is rejected naming it.
#[test]
fn scene_settings_defaults_ranges_and_2d_only_fields() {
    use rheograsp::scene::{KappaRule, SceneSettings};
    let d = SceneSettings::default();
    assert_eq!(d.duration, 1.0);
    assert_eq!(d.dt, None);
    assert_eq!(d.dt_min, 1e-4);
    assert!(d.fix_bottom && d.switching);
    assert_eq!(d.kappa_rule, KappaRule::AllLost);
    assert_eq!(d.release_force, 0.0);
    assert_eq!(d.max_iterations, 30);
    assert_eq!(
        d.layering(),
        rheograsp::contact::layers::LayerMode::Separate
    );
    assert!(d.validate().is_ok() && d.reject_2d_only().is_ok());
    let parsed: SceneSettings = toml::from_str("duration = 1.0").unwrap();
    assert_eq!(parsed, d);
    for (bad, field) in [
        (
            SceneSettings {
                duration: 0.0,
                ..d.clone()
            },
            "scene.duration",
        ),
        (
            SceneSettings {
                dt: Some(f64::NAN),
                ..d.clone()
            },
            "scene.dt",
        ),
        (
            SceneSettings {
                release_force: -1.0,
                ..d.clone()
            },
            "scene.release_force",
        ),
        (
            SceneSettings {
                max_iterations: 1,
                ..d.clone()
            },
            "scene.max_iterations",
        ),
    ] {
        assert_eq!(bad.validate().unwrap_err().0, field);
    }
    // a 3D scene file with a 2D-only field
    let dir = tempfile::tempdir().unwrap();
    let shipped =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenes3d/box-push-sweets1-slab.toml");
    let text = std::fs::read_to_string(&shipped).unwrap();
    assert!(text.contains("[scene]"));
    let bad = text.replacen("[scene]", "[scene]\nlayering = \"conforming\"", 1);
    let file = dir.path().join("bad3d.toml");
    std::fs::write(&file, bad).unwrap();
    let e = rheograsp::scene::run3d::load_scene3d(&file)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad3d.toml") && e.contains("scene.layering") && e.contains("2D only"),
        "{e}"
    );
}
