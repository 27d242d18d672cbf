//! Outputs of a grasp trial: `summary.json` (with the `"grasp"` object),
//! `forces.csv`, `joints.csv`, `forces.svg`, `shapes.json` (+ `shapes.svg`
//! in 2D), the VTK series `shapes.pvd` + `shapes/<snapshot>.vtu` (as the
//! trials write it) and, with `--bag`, a ROS 2 bag folder `bag/`.
//!
//! Everything is computed before anything is written; each file is
//! written atomically (temp file + rename), and the bag is recorded into a
//! hidden temporary folder that is renamed to `bag` only when it is
//! complete, so a failed run leaves no partial output.

use super::error::GraspError;
use super::scene::ObjectModel;
use super::script::{GraspObserver, GraspRun, GraspTrial};
use super::sim::GraspSim;
use crate::hand::JointKind;
use crate::output::atomic::write_file_atomic;
use crate::output::plot::{write_line_plot, write_shapes_plot_in, Band, LinePlot, Series};
use crate::ros::record::{
    BagRecorder, FramePose, JointSample, LinkWrench, RecorderOptions, SimFrame,
};
use nalgebra::{Isometry3, Point3};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn werr(path: &Path, e: impl std::fmt::Display) -> GraspError {
    GraspError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, |x| json!(x))
}

/// The `"grasp"` object of summary.json.
pub fn grasp_json(run: &GraspRun) -> Value {
    json!({
        "contacts": run.contacts.iter().map(|c| json!({
            "link": c.link,
            "onset": opt(c.onset),
            "loss": opt(c.loss),
            "peak_force": c.peak_force,
        })).collect::<Vec<_>>(),
        "peak_grip_force": run.peak_grip_force,
        "held": run.held,
        "max_slip": run.max_slip,
        "residual_dent": run.residual_dent,
        "lift": run.lift.map(|(a, b)| json!([a, b])).unwrap_or(Value::Null),
    })
}

/// summary.json.
pub fn summary_json(trial: &GraspTrial, run: &GraspRun) -> Value {
    let s = &trial.scene;
    json!({
        "name": trial.config.name,
        "description": trial.config.description,
        "file": trial.file,
        "dimension": run.dimension,
        "hand": s.hand.name,
        "mode": format!("{:?}", s.mode).to_lowercase(),
        "dt": run.dt,
        "duration": run.duration,
        "object": {
            "materials": s.material_names,
            "mass": run.object_mass,
            "weight": run.object_mass * trial.config.scene.object.gravity,
            "nodes": run.n_nodes,
            "elements": run.n_elements,
        },
        "phases": run.phases.iter().map(|(l, a, b)| json!({"label": l, "start": a, "end": b})).collect::<Vec<_>>(),
        "steps": run.steps,
        "wall_time": run.wall_time,
        "real_time_factor": run.duration / run.wall_time.max(1e-12),
        "grasp": grasp_json(run),
    })
}

/// forces.csv: `t, grip_force, support_fx, support_fy, support_fz,
/// table_contacts, <link>_fx, <link>_fy, <link>_fz …` (N, world frame;
/// link forces are on the link from the object).
pub fn forces_csv(run: &GraspRun) -> String {
    let mut s = String::from("t,grip_force,support_fx,support_fy,support_fz,table_contacts");
    for l in &run.contact_links {
        s.push_str(&format!(",{l}_fx,{l}_fy,{l}_fz"));
    }
    s.push('\n');
    for x in &run.samples {
        s.push_str(&format!(
            "{},{},{},{},{},{}",
            x.t,
            x.grip_force,
            x.support_force[0],
            x.support_force[1],
            x.support_force[2],
            x.table_contacts
        ));
        for f in &x.link_forces {
            s.push_str(&format!(",{},{},{}", f[0], f[1], f[2]));
        }
        s.push('\n');
    }
    s
}

/// joints.csv: `t, <joint>_position, <joint>_effort …` for every
/// non-fixed joint (m or rad; N or N m).
pub fn joints_csv(run: &GraspRun) -> String {
    let mut s = String::from("t");
    for j in &run.joint_names {
        s.push_str(&format!(",{j}_position,{j}_effort"));
    }
    s.push('\n');
    for x in &run.samples {
        s.push_str(&format!("{}", x.t));
        for (q, e) in x.joint_positions.iter().zip(&x.joint_efforts) {
            s.push_str(&format!(",{q},{e}"));
        }
        s.push('\n');
    }
    s
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<PathBuf, GraspError> {
    let p = dir.join(name);
    write_file_atomic(&p, bytes).map_err(|e| werr(&p, e))?;
    Ok(p)
}

/// Writes every output of a run into `dir` (created if missing); `bag` is
/// a finished bag folder to move to `dir/bag` (replacing an old one).
pub fn write_grasp_outputs(
    dir: &Path,
    trial: &GraspTrial,
    run: &GraspRun,
    bag: Option<&Path>,
) -> Result<Vec<PathBuf>, GraspError> {
    std::fs::create_dir_all(dir).map_err(|e| werr(dir, e))?;
    let mut written = Vec::new();
    let pretty = |v: &Value| serde_json::to_vec_pretty(v).expect("JSON values serialize");
    written.push(write(
        dir,
        "summary.json",
        &pretty(&summary_json(trial, run)),
    )?);
    written.push(write(dir, "forces.csv", forces_csv(run).as_bytes())?);
    written.push(write(dir, "joints.csv", joints_csv(run).as_bytes())?);
    // forces.svg
    let t: Vec<f64> = run.samples.iter().map(|s| s.t).collect();
    let mut series = vec![
        Series::line(
            "grip force",
            t.clone(),
            run.samples.iter().map(|s| s.grip_force).collect(),
        ),
        Series::line(
            "table (−z)",
            t.clone(),
            run.samples.iter().map(|s| -s.support_force[2]).collect(),
        ),
    ];
    for (k, l) in run.contact_links.iter().enumerate() {
        let y: Vec<f64> = run
            .samples
            .iter()
            .map(|s| {
                let f = s.link_forces[k];
                (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt()
            })
            .collect();
        if y.iter().any(|v| *v > 0.0) {
            series.push(Series::line(format!("|F| {l}"), t.clone(), y));
        }
    }
    let plot = LinePlot {
        title: format!("{}: forces", trial.config.name),
        x_label: "t (s)".into(),
        y_label: "force (N)".into(),
        series,
        vertical_bands: run
            .phases
            .iter()
            .filter(|(_, a, b)| b > a)
            .map(|(l, a, b)| Band {
                label: l.clone(),
                x0: *a,
                x1: *b,
            })
            .collect(),
        log_y: false,
    };
    let p = dir.join("forces.svg");
    write_line_plot(&p, &plot).map_err(|e| werr(&p, e))?;
    written.push(p);
    // shapes
    let mut shapes = serde_json::Map::new();
    for s in &run.snapshots {
        shapes.insert(s.label.clone(), json!({"t": s.t, "positions": s.positions}));
    }
    shapes.insert("surface_triangles".into(), json!(run.surface_triangles));
    written.push(write(dir, "shapes.json", &pretty(&Value::Object(shapes)))?);
    if run.dimension == 2 {
        if let Some(plane) = trial.scene.object_plane() {
            let tris: Vec<[usize; 3]> = run
                .surface_triangles
                .iter()
                .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize])
                .collect();
            let shp: Vec<(String, Vec<[f64; 2]>)> = run
                .snapshots
                .iter()
                .map(|s| {
                    (
                        format!("{} (t = {:.2} s)", s.label, s.t),
                        s.positions
                            .iter()
                            .map(|p| {
                                let q = plane.to_plane(&Point3::from(*p));
                                [q.x, q.y]
                            })
                            .collect(),
                    )
                })
                .collect();
            let p = dir.join("shapes.svg");
            write_shapes_plot_in(
                &p,
                &format!("{}: object shapes (plane u, z)", trial.config.name),
                ["u (m)", "z (m)"],
                &tris,
                &shp,
            )
            .map_err(|e| werr(&p, e))?;
            written.push(p);
        }
    }
    written.extend(write_vtk_series(dir, trial, run)?);
    if let Some(b) = bag {
        let target = dir.join("bag");
        if target.exists() {
            std::fs::remove_dir_all(&target).map_err(|e| werr(&target, e))?;
        }
        std::fs::rename(b, &target).map_err(|e| werr(&target, e))?;
        written.push(target);
    }
    Ok(written)
}

/// The VTK series of the object's snapshots: `shapes/<label>.vtu` (the
/// reference mesh with the `displacement` point data, see
/// [`crate::output::vtk`]) and `shapes.pvd` listing them by time. A 3D
/// object is in world coordinates; a 2D object in its plane's (u, z)
/// coordinates, as in shapes.svg.
pub fn write_vtk_series(
    dir: &Path,
    trial: &GraspTrial,
    run: &GraspRun,
) -> Result<Vec<PathBuf>, GraspError> {
    use crate::output::vtk::{write_pvd, write_vtu};
    use nalgebra::{Vector2, Vector3};
    let vtk_dir = dir.join("shapes");
    std::fs::create_dir_all(&vtk_dir).map_err(|e| werr(&vtk_dir, e))?;
    let mut written = Vec::new();
    let mut series = Vec::new();
    for (k, snap) in run.snapshots.iter().enumerate() {
        let file = format!(
            "{k:02}-{}.vtu",
            snap.label
                .chars()
                .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
                .collect::<String>()
        );
        let path = vtk_dir.join(&file);
        match &trial.scene.object {
            ObjectModel::Planar { model, plane } => {
                let pos: Vec<Vector2<f64>> = snap
                    .positions
                    .iter()
                    .map(|p| plane.to_plane(&Point3::from(*p)).coords)
                    .collect();
                write_vtu(&path, &model.mesh, Some(pos.as_slice()), &[], &[])
            }
            ObjectModel::Solid { model } => {
                let pos: Vec<Vector3<f64>> =
                    snap.positions.iter().map(|p| Vector3::from(*p)).collect();
                write_vtu(&path, &model.mesh, Some(pos.as_slice()), &[], &[])
            }
        }
        .map_err(|e| werr(&path, e))?;
        series.push((snap.t, PathBuf::from("shapes").join(file)));
        written.push(path);
    }
    series.sort_by(|a, b| a.0.total_cmp(&b.0));
    let pvd = dir.join("shapes.pvd");
    write_pvd(&pvd, &series).map_err(|e| werr(&pvd, e))?;
    written.push(pvd);
    Ok(written)
}

/// Records sampled steps of a [`GraspSim`] into a ROS 2 bag (topics of
/// [`crate::ros::record`]): joint states, a WrenchStamped per contact link
/// (in the link frame, torque about its origin) and for the table (world
/// frame, about the origin), the object's surface as a TRIANGLE_LIST
/// marker and its nodes as a PointCloud2 (world frame; a 2D object in its
/// plane), TF (world → root from the base pose, parent → child per moving
/// joint; fixed joints once on /tf_static) and /clock.
pub struct BagObserver {
    recorder: Option<BagRecorder>,
    dir: PathBuf,
    wrote_static: bool,
}

impl BagObserver {
    /// Starts a bag at `dir` (must not exist).
    pub fn create(dir: &Path) -> Result<Self, GraspError> {
        let recorder =
            BagRecorder::create(dir, RecorderOptions::default()).map_err(|e| werr(dir, e))?;
        Ok(BagObserver {
            recorder: Some(recorder),
            dir: dir.to_path_buf(),
            wrote_static: false,
        })
    }

    /// Finishes the bag; returns its folder.
    pub fn finish(mut self) -> Result<PathBuf, GraspError> {
        let r = self.recorder.take().expect("finished once");
        r.finish().map_err(|e| werr(&self.dir, e))
    }
}

fn frame_pose(parent: &str, child: &str, x: &Isometry3<f64>) -> FramePose {
    let q = x.rotation.coords;
    FramePose {
        parent: parent.to_string(),
        child: child.to_string(),
        translation: x.translation.vector.into(),
        rotation_xyzw: [q[0], q[1], q[2], q[3]],
    }
}

impl GraspObserver for BagObserver {
    fn sample(&mut self, sim: &GraspSim) -> Result<(), GraspError> {
        let dir = self.dir.clone();
        let rec = self.recorder.as_mut().expect("recording");
        let model = sim.hand_model();
        let poses = sim.link_poses();
        let root = &model.links[model.root].name;
        if !self.wrote_static {
            let fixed: Vec<FramePose> = model
                .joints
                .iter()
                .filter(|j| j.kind == JointKind::Fixed)
                .map(|j| {
                    frame_pose(
                        &model.links[j.parent].name,
                        &model.links[j.child].name,
                        &(poses[j.parent].1.inverse() * poses[j.child].1),
                    )
                })
                .collect();
            if !fixed.is_empty() {
                rec.write_static_transforms(sim.time(), &fixed)
                    .map_err(|e| werr(&dir, e))?;
            }
            self.wrote_static = true;
        }
        let mut tf = vec![frame_pose("world", root, &poses[model.root].1)];
        for j in model.joints.iter().filter(|j| j.kind != JointKind::Fixed) {
            tf.push(frame_pose(
                &model.links[j.parent].name,
                &model.links[j.child].name,
                &(poses[j.parent].1.inverse() * poses[j.child].1),
            ));
        }
        let wrenches: Vec<LinkWrench> = sim
            .contact_links()
            .iter()
            .zip(sim.link_wrenches())
            .map(|(l, (f, m, _))| {
                let li = model.link_index(l).expect("contact links are links");
                let r = poses[li].1.rotation.inverse();
                LinkWrench {
                    link: l.clone(),
                    frame_id: l.clone(),
                    force: (r * f).into(),
                    torque: (r * m).into(),
                }
            })
            .collect();
        let (sf, sm) = sim.support_wrench();
        let joints = JointSample {
            names: sim.joint_names().to_vec(),
            position: sim.joint_positions(),
            velocity: sim.joint_velocities(),
            effort: sim.joint_efforts(),
        };
        let nodes = sim.node_positions();
        let contact = sim.node_contact();
        let tris: Vec<[usize; 3]> = sim
            .surface_triangles()
            .iter()
            .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize])
            .collect();
        rec.record(&SimFrame {
            t: sim.time(),
            node_positions: &nodes,
            node_contact: &contact,
            surface_triangles: &tris,
            wrenches: &wrenches,
            support_wrench: Some([sf.x, sf.y, sf.z, sm.x, sm.y, sm.z]),
            joints: &joints,
            transforms: &tf,
        })
        .map_err(|e| werr(&dir, e))
    }
}
