//! Layered objects (thesis 4.1): separate meshes + interface constraint vs one
//! mesh with per-element materials, and equal layers vs a uniform object.

use rheograsp::contact::layers::*;
use rheograsp::material::MaterialPresets;
use rheograsp::mesh::structured::DiagonalPattern;
use rheograsp::scene::*;
use std::path::Path;

fn layered_text(mode: &str, top: &str, mid: &str) -> String {
    format!(
        r#"
name = "layers"
[object]
shape = "rectangle"
width = 0.06
height = 0.06
thickness = 0.011
mass = 0.05
mesh = [4, 6]
[[layers]]
name = "bottom"
height = 0.02
rows = 2
material = {{ preset = "{top}" }}
[[layers]]
name = "middle"
height = 0.02
rows = 2
material = {{ preset = "{mid}" }}
[[layers]]
name = "top"
height = 0.02
rows = 2
material = {{ preset = "{top}" }}
[[instruments]]
name = "pusher"
shape = "box"
width = 0.02
height = 0.01
path = {{ waypoints = [[0.0, 0.03, 0.065], [5.0, 0.03, 0.063], [8.0, 0.03, 0.063], [9.0, 0.03, 0.065]] }}
[scene]
duration = 12.0
dt = 0.1
dt_min = 0.1
layering = "{mode}"
[output]
sample_interval = 0.1
extra_instants = [8.0]
"#
    )
}

fn run(text: &str) -> (SceneSetup, SceneResult) {
    let cfg: SceneConfig = toml::from_str(text).unwrap();
    let s = resolve_scene(cfg, "layers.toml", Path::new("config/scenes")).unwrap();
    let r = run_scene(&s, |_| {}).unwrap();
    (s, r)
}

fn max_rel(a: &[f64], b: &[f64]) -> f64 {
    let peak = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / peak
}

/// positions of snapshot `label`, keyed by reference position
fn shape_by_ref(s: &SceneSetup, r: &SceneResult, label: &str) -> Vec<([f64; 2], [f64; 2])> {
    let snap = r.snapshots.iter().find(|x| x.label == label).unwrap();
    let mut v: Vec<_> = s
        .model
        .mesh
        .nodes
        .iter()
        .zip(&snap.positions)
        .map(|(x, p)| {
            (
                [(x.x * 1e9).round() / 1e9, (x.y * 1e9).round() / 1e9],
                [p.x, p.y],
            )
        })
        .collect();
    v.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
    v.dedup_by(|a, b| a.0 == b.0);
    v
}

/// Separate meshes tied by interface constraints and one conforming mesh
/// with per-element materials are the same discrete problem (the tie rows
/// u_a = u_b merge the duplicated nodes, whose lumped masses add up to the
/// conforming node's), so forces and shapes must agree to round-off (1e-8
/// relative). Catches a wrong interface row (tried once: a flipped sign in
/// the tie row opens a 2 mm gap), a wrong per-element material assignment
/// or a mass split that loses mass.
#[test]
fn separate_and_conforming_layers_agree() {
    let (ss, rs) = run(&layered_text("separate", "sweets-2-dual", "sweets-1-dual"));
    let (sc, rc) = run(&layered_text(
        "conforming",
        "sweets-2-dual",
        "sweets-1-dual",
    ));
    assert!(!ss.interface_pairs.is_empty() && sc.interface_pairs.is_empty());
    assert!(ss.model.mesh.n_nodes() > sc.model.mesh.n_nodes());
    // interface constraint keeps the meshes together
    assert!(rs.max_interface_gap < 1e-9, "gap {}", rs.max_interface_gap);
    // forces to 1e-8 relative (the same discrete problem)
    assert_eq!(rs.bottom_force.len(), rc.bottom_force.len());
    let e = max_rel(&rs.bottom_force, &rc.bottom_force);
    println!("bottom force: worst relative difference {e:.2e}");
    assert!(e < 1e-8, "bottom force differs by {e}");
    let fi_s: Vec<f64> = rs.instrument_forces.iter().map(|f| f[0][1]).collect();
    let fi_c: Vec<f64> = rc.instrument_forces.iter().map(|f| f[0][1]).collect();
    let e = max_rel(&fi_s, &fi_c);
    println!("instrument force: worst relative difference {e:.2e}");
    assert!(e < 1e-8, "instrument force differs by {e}");
    // shapes: every node position at the end of the hold within 1e-8 of the
    // largest displacement
    let a = shape_by_ref(&ss, &rs, "t=8");
    let b = shape_by_ref(&sc, &rc, "t=8");
    assert_eq!(a.len(), b.len());
    let umax = a
        .iter()
        .map(|(x, p)| ((p[0] - x[0]).powi(2) + (p[1] - x[1]).powi(2)).sqrt())
        .fold(0.0, f64::max);
    assert!(umax > 1e-3);
    for (p, q) in a.iter().zip(&b) {
        assert_eq!(p.0, q.0);
        let d = ((p.1[0] - q.1[0]).powi(2) + (p.1[1] - q.1[1]).powi(2)).sqrt();
        assert!(d < 1e-8 * umax, "node at {:?}: {d}", p.0);
    }
}

#[test]
fn equal_layers_match_uniform_object() {
    let (_, rl) = run(&layered_text("separate", "sweets-1-dual", "sweets-1-dual"));
    let uniform = layered_text("separate", "sweets-1-dual", "sweets-1-dual");
    // the same rectangle as one uniform object, 4 x 6 mesh
    let start = uniform.find("[[layers]]").unwrap();
    let end = uniform.find("[[instruments]]").unwrap();
    let text = format!(
        "{}[material]\npreset = \"sweets-1-dual\"\n{}",
        &uniform[..start],
        &uniform[end..]
    );
    let (su, ru) = run(&text);
    assert!(su.interface_pairs.is_empty());
    // the same discrete problem again (equal layers of 2 rows each = the
    // 4 × 6 uniform mesh): round-off only
    let e = max_rel(&ru.bottom_force, &rl.bottom_force);
    println!("equal layers vs uniform: worst relative difference {e:.2e}");
    assert!(e < 1e-8, "bottom force differs by {e}");
}

#[test]
fn layered_force_lies_between_uniform_bounds() {
    // a soft middle layer makes the object softer than all-stiff and stiffer
    // than all-soft (materials 2 and 1: E1, E2 of 2 larger in sum)
    let peak = |top: &str, mid: &str| {
        let (_, r) = run(&layered_text("separate", top, mid));
        r.bottom_force.iter().copied().fold(0.0, f64::max)
    };
    let mixed = peak("sweets-2-dual", "sweets-1-dual");
    let a = peak("sweets-1-dual", "sweets-1-dual");
    let b = peak("sweets-2-dual", "sweets-2-dual");
    let (lo, hi) = (a.min(b), a.max(b));
    assert!(mixed > lo && mixed < hi, "{lo} < {mixed} < {hi}");
}

#[test]
fn overlapping_or_gapped_layers_are_rejected() {
    let m = MaterialPresets::shipped()
        .get("sweets-1-dual")
        .unwrap()
        .params;
    let layer = |name: &str, y0: f64, h: f64| Layer {
        name: name.into(),
        y0,
        height: h,
        rows: 2,
        material: m,
        density: 1000.0,
        material_name: "x".into(),
    };
    let e = check_stack(&[layer("a", 0.0, 0.02), layer("b", 0.015, 0.02)]).unwrap_err();
    assert!(
        e.to_string().contains("overlaps") && e.to_string().contains("'b'"),
        "{e}"
    );
    let e = check_stack(&[layer("a", 0.0, 0.02), layer("b", 0.025, 0.02)]).unwrap_err();
    assert!(e.to_string().contains("gap"), "{e}");
    assert!(layered_rectangle(
        0.06,
        4,
        &[layer("a", 0.0, 0.02), layer("b", 0.02, 0.02)],
        DiagonalPattern::Symmetric,
        LayerMode::Separate
    )
    .is_ok());
    // in a scene file, with the file and the layer named
    let text = layered_text("separate", "sweets-1-dual", "sweets-1-dual").replacen(
        "name = \"middle\"\nheight = 0.02",
        "name = \"middle\"\nheight = 0.02\ny0 = 0.01",
        1,
    );
    let cfg: SceneConfig = toml::from_str(&text).unwrap();
    let e = resolve_scene(cfg, "layers.toml", Path::new(".")).unwrap_err();
    assert!(
        e.to_string().contains("layers.toml") && e.to_string().contains("overlaps"),
        "{e}"
    );
}
