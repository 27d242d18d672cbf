//! Studies: the thesis's strain-measure comparisons of 3.2.3 run from a TOML
//! file — the push-and-roll scene (Figs. 3.6, 3.7) and the displacement and
//! force sweeps (Figs. 3.4, 3.5) of [`crate::scenario::study`]. Each writes
//! `summary.json`, a CSV of its figures and SVG pictures.

use super::config::{MaterialConfig, TrialError};
use super::output::{write_atomic, RunError};
use crate::fem::StrainMeasure;
use crate::output::plot::{write_line_plot, write_shapes_plot, LinePlot, Series};
use crate::scenario::study::{
    displacement_sweep, force_sweep, push_and_roll, PushRollSpec, SweepSpec,
};
use serde::Deserialize;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Which study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StudyKind {
    PushAndRoll,
    DisplacementSweep,
    ForceSweep,
}

/// `[scene]` of a study file; every field optional with the defaults of
/// [`PushRollSpec`] / [`SweepSpec`] (units there).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyScene {
    pub kind: StudyKind,
    /// Push-and-roll: one strain measure.
    #[serde(default)]
    pub strain: Option<StrainMeasure>,
    /// Sweeps: the strain measures to compare (default cauchy, green).
    #[serde(default)]
    pub strains: Option<Vec<StrainMeasure>>,
    /// Sweeps: displacements (m) or forces (N).
    #[serde(default)]
    pub inputs: Vec<f64>,
    pub radius: Option<f64>,
    pub thickness: Option<f64>,
    pub density: Option<f64>,
    pub speed: Option<f64>,
    pub t_push: Option<f64>,
    pub t_roll: Option<f64>,
    pub t_recover: Option<f64>,
    pub contact_half_angle_deg: Option<f64>,
    pub segments: Option<usize>,
    pub max_area_fraction: Option<f64>,
    pub dt: Option<f64>,
    /// Push-and-roll: "instruments" (default: plate and floor with sticking
    /// contact) or "kinematic" (prescribed boundary arcs).
    pub contact: Option<crate::scenario::study::PushRollContact>,
    pub size: Option<f64>,
    pub divisions: Option<usize>,
    pub t_load: Option<f64>,
    pub t_hold: Option<f64>,
    pub pushed_nodes: Option<usize>,
}

/// A study file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub scene: StudyScene,
    pub material: MaterialConfig,
}

fn perr(file: &str, e: impl std::fmt::Display) -> RunError {
    RunError::Trial(TrialError::File(crate::file_error::FileError::Parse {
        file: file.to_string(),
        message: e.to_string(),
    }))
}

/// Runs a study file and writes its outputs into `out`.
pub fn run_study_file(path: &Path, out: &Path) -> Result<(Value, Vec<PathBuf>), RunError> {
    let file = path.display().to_string();
    let study: StudyFile =
        crate::file_error::load_toml(path).map_err(|e| RunError::Trial(TrialError::File(e)))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let (material, _) = study
        .material
        .resolve(base)
        .map_err(|e| perr(&file, format!("[material] {e}")))?;
    std::fs::create_dir_all(out).map_err(|e| RunError::Write {
        path: out.display().to_string(),
        message: e.to_string(),
    })?;
    let s = &study.scene;
    let mut written = Vec::new();
    let werr = |p: &Path, e: crate::output::plot::PlotError| RunError::Write {
        path: p.display().to_string(),
        message: e.to_string(),
    };
    let summary = match s.kind {
        StudyKind::PushAndRoll => {
            let d = PushRollSpec::default();
            let spec = PushRollSpec {
                radius: s.radius.unwrap_or(d.radius),
                thickness: s.thickness.unwrap_or(d.thickness),
                density: s.density.unwrap_or(d.density),
                material,
                speed: s.speed.unwrap_or(d.speed),
                t_push: s.t_push.unwrap_or(d.t_push),
                t_roll: s.t_roll.unwrap_or(d.t_roll),
                t_recover: s.t_recover.unwrap_or(d.t_recover),
                contact_half_angle_deg: s
                    .contact_half_angle_deg
                    .unwrap_or(d.contact_half_angle_deg),
                segments: s.segments.unwrap_or(d.segments),
                max_area_fraction: s.max_area_fraction.unwrap_or(d.max_area_fraction),
                dt: s.dt.unwrap_or(d.dt),
                contact: s.contact.unwrap_or(d.contact),
            };
            let strain = s.strain.unwrap_or_default();
            let r = push_and_roll(strain, &spec).map_err(|e| perr(&file, e))?;
            let mut csv = String::from("t,area,instrument_fx,instrument_fy\n");
            for h in &r.history {
                csv.push_str(&format!("{},{},{},{}\n", h[0], h[1], h[2], h[3]));
            }
            written.push(write_atomic(out, "history.csv", csv.as_bytes())?);
            let tris: Vec<[usize; 3]> = r.mesh.element_iter().map(|e| [e[0], e[1], e[2]]).collect();
            let shapes: Vec<(String, Vec<[f64; 2]>)> = r
                .shapes
                .iter()
                .map(|(n, t, p)| {
                    (
                        format!("{n} (t = {t:.1} s)"),
                        p.iter().map(|q| [q[0], q[1]]).collect(),
                    )
                })
                .collect();
            let sp = out.join("shapes.svg");
            write_shapes_plot(
                &sp,
                &format!("{}: push and roll", study.name),
                &tris,
                &shapes,
            )
            .map_err(|e| werr(&sp, e))?;
            written.push(sp);
            json!({
                "name": study.name, "description": study.description, "kind": "push-and-roll",
                "strain": strain, "material": material,
                "contact": spec.contact,
                "kinematic_contact": spec.contact == crate::scenario::study::PushRollContact::Kinematic,
                "t_roll": spec.t_roll, "roll_distance": spec.speed * spec.t_roll,
                "area_initial": r.area_initial, "area_pushed": r.area_pushed,
                "area_rolled": r.area_rolled, "area_final": r.area_final,
                "area_ratio_final": r.area_ratio_final, "area_ratio_max": r.area_ratio_max,
                "rotation_rolled": r.rotation_rolled,
            })
        }
        StudyKind::DisplacementSweep | StudyKind::ForceSweep => {
            let d = SweepSpec::default();
            let spec = SweepSpec {
                size: s.size.unwrap_or(d.size),
                divisions: s.divisions.unwrap_or(d.divisions),
                thickness: s.thickness.unwrap_or(d.thickness),
                density: s.density.unwrap_or(d.density),
                material,
                t_load: s.t_load.unwrap_or(d.t_load),
                t_hold: s.t_hold.unwrap_or(d.t_hold),
                t_recover: s.t_recover.unwrap_or(d.t_recover),
                pushed_nodes: s.pushed_nodes.unwrap_or(d.pushed_nodes),
                dt: s.dt.unwrap_or(d.dt),
            };
            if s.inputs.is_empty() {
                return Err(perr(
                    &file,
                    "[scene] inputs: give at least one displacement (m) or force (N)",
                ));
            }
            let strains = s
                .strains
                .clone()
                .unwrap_or(vec![StrainMeasure::Cauchy, StrainMeasure::Green]);
            let disp = s.kind == StudyKind::DisplacementSweep;
            let mut csv = String::from("strain,input,loaded_output,residual\n");
            let mut series = Vec::new();
            let mut table = Vec::new();
            for strain in &strains {
                let pts = if disp {
                    displacement_sweep(*strain, &spec, &s.inputs)
                } else {
                    force_sweep(*strain, &spec, &s.inputs)
                }
                .map_err(|e| perr(&file, e))?;
                for p in &pts {
                    csv.push_str(&format!(
                        "{},{},{},{}\n",
                        strain.name(),
                        p.input,
                        p.loaded_output,
                        p.residual
                    ));
                    table.push(json!({"strain": strain, "input": p.input, "loaded_output": p.loaded_output, "residual": p.residual}));
                }
                series.push(Series::line(
                    strain.name(),
                    pts.iter().map(|p| p.input).collect(),
                    pts.iter().map(|p| p.loaded_output).collect(),
                ));
            }
            written.push(write_atomic(out, "sweep.csv", csv.as_bytes())?);
            let plot = LinePlot {
                title: format!(
                    "{}: {}",
                    study.name,
                    if disp {
                        "bottom force vs displacement (Fig. 3.4)"
                    } else {
                        "displacement vs force (Fig. 3.5)"
                    }
                ),
                x_label: if disp {
                    "pushed displacement (m)"
                } else {
                    "pulling force (N)"
                }
                .into(),
                y_label: if disp {
                    "bottom force at end of push (N)"
                } else {
                    "corner displacement (m)"
                }
                .into(),
                series,
                vertical_bands: vec![],
                log_y: false,
            };
            let sp = out.join("sweep.svg");
            write_line_plot(&sp, &plot).map_err(|e| werr(&sp, e))?;
            written.push(sp);
            json!({
                "name": study.name, "description": study.description,
                "kind": if disp { "displacement-sweep" } else { "force-sweep" },
                "material": material, "points": table,
            })
        }
    };
    let bytes = serde_json::to_vec_pretty(&summary).expect("JSON values serialize");
    written.insert(0, write_atomic(out, "summary.json", &bytes)?);
    Ok((summary, written))
}
