//! Running a resolved trial and writing its outputs: summary.json,
//! forces.csv, mesh.json, shapes.json and the plots. Each file is written to
//! a temporary name in the output folder and renamed, so it appears whole or
//! not at all; other files in the folder are left alone.

use super::config::{ObjectShape, ResolvedTrial, TrialError};
use super::protocol::{ProtocolError, ProtocolResult, PushMode};
use crate::fem::FeModel;
use crate::mesh::structured::rectangle;
use crate::mesh::Mesh;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Errors while running a trial or writing its outputs.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Trial(#[from] TrialError),
    #[error("{file}: {source}")]
    Model {
        file: String,
        #[source]
        source: crate::fem::ModelError,
    },
    #[error("{file}: simulation failed: {source}")]
    Protocol {
        file: String,
        #[source]
        source: ProtocolError,
    },
    #[error("cannot write {path}: {message}")]
    Write { path: String, message: String },
}

/// Builds the 2D mesh of a trial's object.
pub fn build_mesh(trial: &ResolvedTrial) -> Result<Mesh<2>, TrialError> {
    let o = &trial.config.object;
    let mesh_err = |message: String| TrialError::Mesh {
        file: trial.file.clone(),
        message,
    };
    match o.shape {
        ObjectShape::Rectangle => {
            let d = o.divisions();
            rectangle(
                o.width.unwrap_or_default(),
                o.height.unwrap_or_default(),
                d[0],
                d[1],
                o.pattern,
            )
            .map_err(|e| mesh_err(e.to_string()))
        }
        ObjectShape::Box => Err(mesh_err("\"box\" is a 3D shape (set dimension = 3)".into())),
        ObjectShape::Polygon => crate::trial::polygon_mesh(trial).map_err(mesh_err),
        ObjectShape::Mesh => crate::trial::file_mesh(trial).map_err(mesh_err),
    }
}

/// Builds the 3D mesh of a trial's object (`shape = "box"` or a Gmsh file).
pub fn build_mesh_3d(trial: &ResolvedTrial) -> Result<Mesh<3>, TrialError> {
    let o = &trial.config.object;
    let mesh_err = |message: String| TrialError::Mesh {
        file: trial.file.clone(),
        message,
    };
    match o.shape {
        ObjectShape::Box => {
            let d = o.divisions();
            crate::mesh::box3d::box_tets(
                o.width.unwrap_or_default(),
                o.thickness,
                o.height.unwrap_or_default(),
                d[0],
                d[1],
                d[2],
            )
            .map_err(|e| mesh_err(e.to_string()))
        }
        ObjectShape::Mesh => {
            let rel = o.mesh_file.clone().unwrap_or_default();
            let (mut mesh, _) = crate::mesh::gmsh::load_msh3(trial.base.join(rel))
                .map_err(|e| mesh_err(e.to_string()))?;
            let (lo, hi) = mesh.bounding_box();
            let tol = 1e-9 * (hi - lo).norm();
            if mesh.node_set("bottom").is_empty() {
                let b = mesh.nodes_where(2, lo[2], tol);
                mesh.set_node_set("bottom", b);
            }
            if mesh.node_set("top").is_empty() {
                let t = mesh.nodes_where(2, hi[2], tol);
                mesh.set_node_set("top", t);
            }
            mesh.regions = vec![0; mesh.n_elements()];
            Ok(mesh)
        }
        _ => Err(mesh_err("a 3D object is \"box\" or \"mesh\"".into())),
    }
}

/// Builds the 3D FE model of a trial (density = mass / volume).
pub fn build_model_3d(trial: &ResolvedTrial) -> Result<FeModel<3>, RunError> {
    let mesh = build_mesh_3d(trial)?;
    let density = trial.config.object.mass / mesh.measure();
    FeModel::new(
        mesh,
        vec![trial.material],
        vec![density],
        trial.model_options,
    )
    .map_err(|source| RunError::Model {
        file: trial.file.clone(),
        source,
    })
}

/// Builds the FE model of a trial (density = mass / (area · thickness)).
pub fn build_model(trial: &ResolvedTrial) -> Result<FeModel<2>, RunError> {
    if trial.config.object.dimension != 2 {
        return Err(RunError::Trial(TrialError::File(
            crate::file_error::FileError::Field {
                file: trial.file.clone(),
                field: "object.dimension".into(),
                message: "this is a 3D trial; use the 3D runner".into(),
            },
        )));
    }
    let mesh = build_mesh(trial)?;
    let area = mesh.measure();
    let o = &trial.config.object;
    let density = o.mass / (area * o.thickness);
    FeModel::new(
        mesh,
        vec![trial.material],
        vec![density],
        trial.model_options,
    )
    .map_err(|source| RunError::Model {
        file: trial.file.clone(),
        source,
    })
}

/// Output of [`run_trial`] / [`run_trial_3d`].
pub struct TrialRun<const D: usize = 2> {
    pub model: FeModel<D>,
    pub result: ProtocolResult<D>,
    /// Seconds spent in the simulation itself.
    pub wall_time: f64,
    pub summary: Value,
}

/// Runs a 2D trial (no files written).
pub fn run_trial(trial: &ResolvedTrial, progress: impl FnMut(f64)) -> Result<TrialRun, RunError> {
    let model = build_model(trial)?;
    run_model(trial, model, progress)
}

/// Runs a 3D trial (no files written).
pub fn run_trial_3d(
    trial: &ResolvedTrial,
    progress: impl FnMut(f64),
) -> Result<TrialRun<3>, RunError> {
    let model = build_model_3d(trial)?;
    run_model(trial, model, progress)
}

/// Runs the protocol of a trial on a given model.
pub fn run_model<const D: usize>(
    trial: &ResolvedTrial,
    model: FeModel<D>,
    progress: impl FnMut(f64),
) -> Result<TrialRun<D>, RunError>
where
    crate::world::Dim<D>: crate::world::DimOps<D>,
{
    run_model_observed(trial, model, progress, &mut ())
}

/// [`run_model`] with an observer of every step (a ROS 2 bag, see
/// [`crate::ros::scenario`]).
pub fn run_model_observed<const D: usize>(
    trial: &ResolvedTrial,
    model: FeModel<D>,
    progress: impl FnMut(f64),
    observer: &mut impl crate::scenario::observe::ScenarioObserver<D>,
) -> Result<TrialRun<D>, RunError>
where
    crate::world::Dim<D>: crate::world::DimOps<D>,
{
    let c = &trial.config;
    let start = Instant::now();
    let result = crate::scenario::protocol::run_protocol_observed(
        &model,
        &c.protocol,
        &c.integrator,
        c.output.sample_interval,
        &c.output.extra_instants,
        progress,
        observer,
    )
    .map_err(|source| RunError::Protocol {
        file: trial.file.clone(),
        source,
    })?;
    let wall_time = start.elapsed().as_secs_f64();
    let summary = summary_json(trial, &model, &result, wall_time);
    Ok(TrialRun {
        model,
        result,
        wall_time,
        summary,
    })
}

fn summary_json<const D: usize>(
    trial: &ResolvedTrial,
    model: &FeModel<D>,
    r: &ProtocolResult<D>,
    wall: f64,
) -> Value {
    let c = &trial.config;
    let m = &trial.material;
    let (lo, hi) = model.mesh.bounding_box();
    let dim = D;
    let height = hi[D - 1] - lo[D - 1];
    let thickness = if D == 3 {
        hi[1] - lo[1]
    } else {
        c.object.thickness
    };
    let dt = match c.integrator.dt {
        Some(dt) => json!(dt),
        None => Value::Null,
    };
    json!({
        "name": c.name,
        "description": c.description,
        "file": trial.file,
        "dimension": dim,
        "strain": c.object.strain,
        "plane": c.object.plane,
        "material": {
            "preset": trial.material_name,
            "gamma": m.gamma, "E1": m.E1, "E2": m.E2,
            "c1": m.c1, "c2": m.c2, "c3": m.c3,
            "alpha1": m.alpha1, "alpha2": m.alpha2,
            "c1_load": m.c1 + m.alpha1, "c1_unload": m.c1 - m.alpha1,
            "c2_load": m.c2 + m.alpha2, "c2_unload": m.c2 - m.alpha2,
        },
        "object": {
            "shape": c.object.shape,
            "width": hi[0] - lo[0],
            "height": height,
            "thickness": thickness,
            "mass": c.object.mass,
            "area": model.mesh.measure(),
            "density": model.densities[0],
            "mass_matrix": c.object.mass_matrix,
            "gravity": c.object.gravity,
        },
        "protocol": {
            "push": match c.protocol.push { PushMode::Top => "top", PushMode::Center => "center" },
            "push_width": match c.protocol.push {
                PushMode::Top => hi[0] - lo[0],
                PushMode::Center => c.protocol.push_width.unwrap_or(0.0),
            },
            "velocity": c.protocol.velocity,
            "displacement": c.protocol.applied_displacement(),
            "displacement_nominal": c.protocol.displacement,
            "t_push": c.protocol.t_push,
            "t_hold": c.protocol.t_hold,
            "t_recover": c.protocol.t_recover,
        },
        "mesh": {
            "nodes": model.mesh.n_nodes(),
            "elements": model.mesh.n_elements(),
            "divisions": if matches!(c.object.shape, ObjectShape::Rectangle | ObjectShape::Box) { json!(c.object.divisions()) } else { Value::Null },
        },
        "integrator": {
            "name": c.integrator.name,
            "dt": dt,
            "dt_min": c.integrator.dt_min,
            "omega": c.integrator.omega,
            "steps": r.steps,
        },
        "output": {
            "sample_interval": c.output.sample_interval,
            "extra_instants": c.output.extra_instants,
        },
        "results": {
            "peak_bottom_force": r.peak_bottom_force,
            "bottom_force_end_of_hold": r.bottom_force_end_of_hold,
            "residual_top_center": r.residual_top_center,
            "top_center_node": r.top_center_node,
            "wall_time": wall,
        }
    })
}

/// Writes `bytes` to `dir/name` atomically (temp file + rename, see
/// [`crate::output::atomic`]).
pub fn write_atomic(dir: &Path, name: &str, bytes: &[u8]) -> Result<PathBuf, RunError> {
    let path = dir.join(name);
    crate::output::atomic::write_file_atomic(&path, bytes).map_err(|e| RunError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    Ok(path)
}

fn positions_json<const D: usize>(p: &[nalgebra::SVector<f64, D>]) -> Value {
    Value::Array(p.iter().map(|q| json!(q.as_slice())).collect())
}

/// Writes every output of a run into `dir` (created if missing): the JSON
/// and CSV files, the pictures, and a VTK series `shapes.pvd` +
/// `shapes/<name>.vtu` (displacement point data) for ParaView.
pub fn write_outputs<const D: usize>(
    dir: &Path,
    trial: &ResolvedTrial,
    run: &TrialRun<D>,
) -> Result<Vec<PathBuf>, RunError> {
    std::fs::create_dir_all(dir).map_err(|e| RunError::Write {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let r = &run.result;
    let mesh = &run.model.mesh;
    let mut written = Vec::new();
    let pretty = |v: &Value| serde_json::to_vec_pretty(v).expect("JSON values serialize");
    written.push(write_atomic(dir, "summary.json", &pretty(&run.summary))?);

    let mut csv = String::from("t,bottom_force,pusher_force\n");
    for i in 0..r.t.len() {
        csv.push_str(&format!(
            "{},{},{}\n",
            r.t[i], r.bottom_force[i], r.pusher_force[i]
        ));
    }
    written.push(write_atomic(dir, "forces.csv", csv.as_bytes())?);

    let mesh_json = json!({
        "nodes": positions_json(&mesh.nodes),
        "elements": mesh.element_iter().map(|e| json!(e)).collect::<Vec<_>>(),
        "bottom": r.bottom_nodes,
        "top": r.pushed_nodes,
        "top_all": mesh.node_set("top"),
    });
    written.push(write_atomic(dir, "mesh.json", &pretty(&mesh_json))?);

    let mut shapes = serde_json::Map::new();
    for (name, t, pos) in &r.shapes {
        shapes.insert(
            name.clone(),
            json!({"t": t, "positions": positions_json(pos)}),
        );
    }
    written.push(write_atomic(
        dir,
        "shapes.json",
        &pretty(&Value::Object(shapes)),
    )?);

    let vtk_dir = dir.join("shapes");
    let verr = |e: crate::output::vtk::VtkError| RunError::Write {
        path: vtk_dir.display().to_string(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(&vtk_dir).map_err(|e| RunError::Write {
        path: vtk_dir.display().to_string(),
        message: e.to_string(),
    })?;
    let mut series = Vec::new();
    for (name, t, pos) in &r.shapes {
        let file = format!("{}.vtu", name.replace(['=', ' ', '/'], "_"));
        let path = vtk_dir.join(&file);
        crate::output::vtk::write_vtu(&path, mesh, Some(pos), &[], &[]).map_err(verr)?;
        series.push((*t, PathBuf::from("shapes").join(file)));
        written.push(path);
    }
    series.sort_by(|a, b| a.0.total_cmp(&b.0));
    let pvd = dir.join("shapes.pvd");
    crate::output::vtk::write_pvd(&pvd, &series).map_err(verr)?;
    written.push(pvd);

    written.extend(crate::trial::plots::write_trial_plots(dir, trial, run)?);
    Ok(written)
}
