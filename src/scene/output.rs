//! Running a scene file and writing its outputs: summary.json, forces.csv,
//! instruments.csv, shapes.json, mesh.json and plots (forces.svg,
//! shapes.svg). Every file is written atomically.

#![allow(clippy::result_large_err)] // see config.rs

use super::config::{load_scene, SceneError, SceneSetup};
use super::run::{run_scene_observed, SceneResult};
use crate::output::plot::{write_line_plot, write_shapes_plot, LinePlot, Series};
use crate::trial::output::write_atomic;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// A finished scene run.
pub struct SceneRun {
    pub setup: SceneSetup,
    pub result: SceneResult,
    pub summary: Value,
}

/// Loads and runs a scene file (no files written).
pub fn run_scene_file(path: &Path) -> Result<SceneRun, SceneError> {
    let setup = load_scene(path)?;
    run_setup(setup)
}

/// Runs a resolved scene.
pub fn run_setup(setup: SceneSetup) -> Result<SceneRun, SceneError> {
    run_setup_observed(setup, &mut ())
}

/// [`run_setup`] with an observer of every step (a ROS 2 bag).
pub fn run_setup_observed(
    setup: SceneSetup,
    observer: &mut impl crate::scenario::observe::ScenarioObserver<2>,
) -> Result<SceneRun, SceneError> {
    let result =
        run_scene_observed(&setup, |_| {}, observer).map_err(|source| SceneError::Run {
            file: setup.file.clone(),
            source,
        })?;
    let summary = summary_json(&setup, &result);
    Ok(SceneRun {
        setup,
        result,
        summary,
    })
}

/// summary.json of a run.
pub fn summary_json(setup: &SceneSetup, r: &SceneResult) -> Value {
    let m = &setup.model;
    let (lo, hi) = m.mesh.bounding_box();
    let per: Vec<Value> = setup
        .instruments
        .iter()
        .enumerate()
        .map(|(i, inst)| {
            let peak = r
                .instrument_forces
                .iter()
                .map(|f| (f[i][0].powi(2) + f[i][1].powi(2)).sqrt())
                .fold(0.0, f64::max);
            json!({"name": inst.name, "onset": r.onset[i], "loss": r.loss[i], "peak_force": peak})
        })
        .collect();
    json!({
        "name": setup.name,
        "description": setup.config.as_ref().map(|c| c.description.clone()).unwrap_or_default(),
        "file": setup.file,
        "dimension": 2,
        "material": {
            "preset": setup.material_name,
            "params": m.materials,
        },
        "object": {
            "width": hi[0] - lo[0],
            "height": hi[1] - lo[1],
            "thickness": m.options.thickness,
            "mass": m.total_mass(),
            "area": m.mesh.measure(),
            "densities": m.densities,
            "gravity": m.options.gravity,
        },
        "mesh": {
            "nodes": m.mesh.n_nodes(),
            "elements": m.mesh.n_elements(),
            "final_nodes": r.final_model.mesh.n_nodes(),
            "final_elements": r.final_model.mesh.n_elements(),
        },
        "scene": setup.settings,
        "instruments": setup.instruments.iter().map(|i| i.to_json()).collect::<Vec<_>>(),
        "layers": setup.layers,
        "contact": {
            "max_penetration": r.max_penetration,
            "kappa_switch": r.kappa_switch,
            "kappa_switches": r.kappa_switches,
            "per_instrument": per,
            "max_interface_gap": r.max_interface_gap,
            "remeshes": r.remeshes,
        },
        "results": {
            "peak_bottom_force": r.bottom_force.iter().copied().fold(0.0, f64::max),
            "steps": r.steps,
            "solves": r.solves,
            "wall_time": r.wall_time,
        },
    })
}

/// Writes every output of a run into `dir` (created if missing).
pub fn write_scene_outputs(dir: &Path, run: &SceneRun) -> Result<Vec<PathBuf>, SceneError> {
    let werr = |e: crate::trial::output::RunError| SceneError::Write {
        path: dir.display().to_string(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(|e| SceneError::Write {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let r = &run.result;
    let insts = &run.setup.instruments;
    let pretty = |v: &Value| serde_json::to_vec_pretty(v).unwrap_or_default();
    let mut out = Vec::new();
    out.push(write_atomic(dir, "summary.json", &pretty(&run.summary)).map_err(werr)?);

    let mut csv = String::from("t,bottom_force");
    for i in insts {
        csv.push_str(&format!(",{0}_fx,{0}_fy,{0}_torque,{0}_contacts", i.name));
    }
    csv.push('\n');
    for k in 0..r.t.len() {
        csv.push_str(&format!("{},{}", r.t[k], r.bottom_force[k]));
        for i in 0..insts.len() {
            let f = &r.instrument_forces[k][i];
            csv.push_str(&format!(
                ",{},{},{},{}",
                f[0], f[1], f[2], r.contact_counts[k][i]
            ));
        }
        csv.push('\n');
    }
    out.push(write_atomic(dir, "forces.csv", csv.as_bytes()).map_err(werr)?);

    let mut csv = String::from("t");
    for i in insts {
        csv.push_str(&format!(",{0}_x,{0}_y,{0}_angle", i.name));
    }
    csv.push('\n');
    for k in 0..r.t.len() {
        csv.push_str(&format!("{}", r.t[k]));
        for p in &r.poses[k] {
            csv.push_str(&format!(",{},{},{}", p[0], p[1], p[2]));
        }
        csv.push('\n');
    }
    out.push(write_atomic(dir, "instruments.csv", csv.as_bytes()).map_err(werr)?);

    let mut shapes = serde_json::Map::new();
    for s in &r.snapshots {
        shapes.insert(
            s.label.clone(),
            json!({"t": s.t, "positions": s.points(), "elements": s.triangles()}),
        );
    }
    out.push(write_atomic(dir, "shapes.json", &pretty(&Value::Object(shapes))).map_err(werr)?);
    let mesh = &run.setup.model.mesh;
    let mesh_json = json!({
        "nodes": mesh.nodes.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>(),
        "elements": mesh.element_iter().collect::<Vec<_>>(),
        "regions": mesh.regions,
        "bottom": mesh.node_set("bottom"),
        "top": mesh.node_set("top"),
    });
    out.push(write_atomic(dir, "mesh.json", &pretty(&mesh_json)).map_err(werr)?);

    // plots
    let perr = |e: crate::output::plot::PlotError| SceneError::Write {
        path: dir.display().to_string(),
        message: e.to_string(),
    };
    let mut series = vec![Series::line("bottom", r.t.clone(), r.bottom_force.clone())];
    for (i, inst) in insts.iter().enumerate() {
        series.push(Series::line(
            format!("{} (-Fy)", inst.name),
            r.t.clone(),
            r.instrument_forces.iter().map(|f| -f[i][1]).collect(),
        ));
    }
    let plot = LinePlot {
        title: run.setup.name.clone(),
        x_label: "t (s)".into(),
        y_label: "force (N)".into(),
        series,
        vertical_bands: Vec::new(),
        log_y: false,
    };
    let p = dir.join("forces.svg");
    write_line_plot(&p, &plot).map_err(perr)?;
    out.push(p);
    // shapes sharing the initial mesh
    let elements0 = &r.snapshots[0].elements;
    let same: Vec<(String, Vec<[f64; 2]>)> = r
        .snapshots
        .iter()
        .filter(|s| &s.elements == elements0)
        .map(|s| (s.label.clone(), s.points()))
        .collect();
    let p = dir.join("shapes.svg");
    write_shapes_plot(&p, &run.setup.name, &r.snapshots[0].triangles(), &same).map_err(perr)?;
    out.push(p);
    if let Some(last) = r.snapshots.last() {
        if &last.elements != elements0 {
            let p = dir.join("shapes-remeshed.svg");
            let same: Vec<(String, Vec<[f64; 2]>)> = r
                .snapshots
                .iter()
                .filter(|s| s.elements == last.elements)
                .map(|s| (s.label.clone(), s.points()))
                .collect();
            write_shapes_plot(&p, &run.setup.name, &last.triangles(), &same).map_err(perr)?;
            out.push(p);
        }
    }
    Ok(out)
}

/// Contact benchmark figures (for `rheograsp bench`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct ContactBench {
    /// Fig. 4.5 scene: nodes, simulated time (s), wall time (s) and
    /// simulated / wall ratio.
    pub fig45_nodes: usize,
    pub fig45_simulated: f64,
    pub fig45_wall: f64,
    pub fig45_realtime_factor: f64,
    /// Fig. 4.9 scene: wall time of its remeshing event (s), of the remesh
    /// and transfer alone (s), and node counts.
    pub remesh_wall: f64,
    pub remesh_only_wall: f64,
    pub remesh_nodes_before: usize,
    pub remesh_nodes_after: usize,
    /// Fig. 4.5 scene: mean wall time (s) of one `World::step` during the
    /// hold (t = 5 → 7 s, contacts held, no contact changes) and the number
    /// of nodes in contact then.
    pub world_step_wall: f64,
    pub world_step_contacts: usize,
    /// The same with the contact rows in the KKT system
    /// ([`crate::world::World::set_superposition`]`(false)`: one masked
    /// factorization reused while the contact set stays).
    pub world_step_wall_kkt: f64,
}

/// Runs the shipped Fig. 4.5 (switching) and Fig. 4.9 scenes from
/// `scene_dir` (normally config/scenes) and reports their timings.
pub fn contact_benchmark(scene_dir: &Path) -> Result<ContactBench, SceneError> {
    let a = run_scene_file(&scene_dir.join("fig4-5-semicircle-switching.toml"))?;
    let b = run_scene_file(&scene_dir.join("fig4-9-narrow-remesh.toml"))?;
    let ev = b.result.remeshes.first();
    let (world_step_wall, world_step_contacts) = hold_step_timing(&a.setup, true)?;
    let (world_step_wall_kkt, _) = hold_step_timing(&a.setup, false)?;
    Ok(ContactBench {
        fig45_nodes: a.setup.model.mesh.n_nodes(),
        fig45_simulated: a.setup.settings.duration,
        fig45_wall: a.result.wall_time,
        fig45_realtime_factor: a.setup.settings.duration / a.result.wall_time.max(1e-12),
        remesh_wall: ev.map(|e| e.wall_time).unwrap_or(f64::NAN),
        remesh_only_wall: ev.map(|e| e.remesh_time).unwrap_or(f64::NAN),
        remesh_nodes_before: ev.map(|e| e.nodes_before).unwrap_or(0),
        remesh_nodes_after: ev.map(|e| e.nodes_after).unwrap_or(0),
        world_step_wall,
        world_step_contacts,
        world_step_wall_kkt,
    })
}

/// Steps the scene's world to t = 5 s, then times the steps to 7 s, with
/// the contact rows by superposition (the scenes' default) or in the KKT
/// system.
fn hold_step_timing(setup: &SceneSetup, superposition: bool) -> Result<(f64, usize), SceneError> {
    use crate::scenario::scene::{scene_clock, scene_world};
    use crate::world::StepInputs;
    let p = setup.params();
    let mut world = scene_world(&setup.model, &setup.instruments, &setup.interface_pairs, &p);
    if !superposition {
        world.set_superposition(false);
    }
    let mut clock = scene_clock(&setup.model, &setup.instruments, &p);
    let err = |source| SceneError::Run {
        file: setup.file.clone(),
        source,
    };
    let mut step = |world: &mut crate::world::World<2>| -> Result<(), SceneError> {
        let plan = clock.plan(world.time());
        let inputs = StepInputs {
            t_end: plan.lands_on,
            ..StepInputs::default()
        };
        world.step(plan.h, &inputs).map_err(err)?;
        clock.advance(&plan);
        Ok(())
    };
    while world.time() < 5.0 {
        step(&mut world)?;
    }
    let (n0, start) = (world.steps(), std::time::Instant::now());
    while world.time() < 7.0 {
        step(&mut world)?;
    }
    let n = (world.steps() - n0).max(1);
    Ok((
        start.elapsed().as_secs_f64() / n as f64,
        world.contacts().len(),
    ))
}
