//! Experiment folders (the input of `rheograsp estimate`): `experiment.toml`,
//! `force.csv` and `markers.csv` (thesis 6.1–6.2: a flat object pushed at
//! constant velocity, held, released; force measured under the object
//! continuously, the face photographed initially, at the end of the hold and
//! after recovery).
//!
//! Every error names the file and, where there is one, the line.

use crate::trial::protocol::{ProtocolSpec, PushMode};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Problems with an experiment folder.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    /// A problem at a known place: `line` = 0 means "the whole file".
    #[error("{}{}: {}", file, fmt_line(*line), message)]
    Invalid {
        file: String,
        line: usize,
        message: String,
    },
    #[error("cannot write {path}: {message}")]
    Write { path: String, message: String },
}

fn fmt_line(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(":{line}")
    }
}

/// `[object]` of experiment.toml: the measured block (the 2D model is the
/// W × H face, thickness T carried by the plane-strain model, Tables 6.1, 6.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Width W (m), > 0. Required.
    pub width: f64,
    /// Height H (m), > 0 (the push is along H). Required.
    pub height: f64,
    /// Thickness T (m), > 0. Required.
    pub thickness: f64,
    /// Mass (kg), > 0; density = mass / (W H T). Required.
    pub mass: f64,
}

/// `[model]` of experiment.toml: how the object is modelled for the fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelSpec {
    /// FE mesh [nx, ny] of the W × H rectangle (symmetric diagonals), each
    /// ≥ 1. Default [4, 4] (thesis 5.1.1).
    pub mesh: [usize; 2],
    /// Dashpot viscosity c3 (Pa·s), > 0, fixed in advance (thesis 6.3:
    /// 100 Pa·s). Default 100.
    pub c3: f64,
}

impl Default for ModelSpec {
    fn default() -> Self {
        Self {
            mesh: [4, 4],
            c3: 100.0,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExperimentToml {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    description: String,
    object: ObjectSpec,
    protocol: ProtocolSpec,
    #[serde(default)]
    model: ModelSpec,
    /// Free-form provenance (e.g. written by `synth`), kept but not used.
    #[serde(default)]
    provenance: Option<toml::Table>,
}

/// One marker drawn on the face: positions (m) in the object's frame
/// (origin at the bottom-left corner, y up) in the initial photo, at the end
/// of the hold and after recovery.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    pub x0: [f64; 2],
    pub held: [f64; 2],
    pub fin: [f64; 2],
}

impl Marker {
    /// Held displacement x_held − x0 (m).
    pub fn held_displacement(&self) -> [f64; 2] {
        [self.held[0] - self.x0[0], self.held[1] - self.x0[1]]
    }
    /// Final (residual) displacement x_final − x0 (m).
    pub fn final_displacement(&self) -> [f64; 2] {
        [self.fin[0] - self.x0[0], self.fin[1] - self.x0[1]]
    }
}

/// A loaded, validated experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// Name (experiment.toml `name`, else the folder name).
    pub name: String,
    pub description: String,
    pub object: ObjectSpec,
    pub protocol: ProtocolSpec,
    pub model: ModelSpec,
    /// Force samples: times (s), strictly increasing, ≥ 0.
    pub t: Vec<f64>,
    /// Bottom force (N, compressive positive) at `t`.
    pub force: Vec<f64>,
    pub markers: Vec<Marker>,
    /// Provenance table (free form), if any.
    pub provenance: Option<toml::Table>,
    /// Folder it was read from (empty if built in memory).
    pub dir: String,
}

impl Experiment {
    /// Applied displacement velocity · t_push (m).
    pub fn applied_displacement(&self) -> f64 {
        self.protocol.applied_displacement()
    }

    /// Checks everything that [`load_experiment`] checks, for an experiment
    /// built in memory; errors name `file` = "<experiment>/<part>".
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let f = |part: &str| {
            format!(
                "{}/{}",
                if self.dir.is_empty() {
                    "<experiment>"
                } else {
                    &self.dir
                },
                part
            )
        };
        validate_meta(
            &self.object,
            &self.protocol,
            &self.model,
            &f("experiment.toml"),
            "",
        )?;
        if self.t.len() != self.force.len() {
            return Err(invalid(
                &f("force.csv"),
                0,
                format!("{} times but {} forces", self.t.len(), self.force.len()),
            ));
        }
        check_force(&self.t, &self.force, &f("force.csv"), &|i| i + 2)?;
        check_markers(&self.markers, &self.object, &f("markers.csv"), &|i| i + 2)?;
        Ok(())
    }
}

fn invalid(file: &str, line: usize, message: String) -> ExperimentError {
    ExperimentError::Invalid {
        file: file.to_string(),
        line,
        message,
    }
}

/// Line (1-based) of `key = ...` inside `[section]` of a TOML text, 0 if not found.
fn line_of(text: &str, section: &str, key: &str) -> usize {
    let mut current = String::new();
    for (i, raw) in text.lines().enumerate() {
        let l = raw.trim();
        if l.starts_with('[') {
            current = l.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            if key.is_empty() && current == section {
                return i + 1;
            }
            continue;
        }
        if current == section && !key.is_empty() {
            if let Some((k, _)) = l.split_once('=') {
                if k.trim() == key {
                    return i + 1;
                }
            }
        }
    }
    0
}

fn validate_meta(
    o: &ObjectSpec,
    p: &ProtocolSpec,
    m: &ModelSpec,
    file: &str,
    text: &str,
) -> Result<(), ExperimentError> {
    let pos = |sec: &str, key: &str, v: f64, unit: &str| {
        if v > 0.0 && v.is_finite() {
            Ok(())
        } else {
            Err(invalid(
                file,
                line_of(text, sec, key),
                format!("[{sec}] {key} must be > 0 {unit}, got {v}"),
            ))
        }
    };
    pos("object", "width", o.width, "m")?;
    pos("object", "height", o.height, "m")?;
    pos("object", "thickness", o.thickness, "m")?;
    pos("object", "mass", o.mass, "kg")?;
    p.validate().map_err(|(field, message)| {
        invalid(
            file,
            line_of(text, "protocol", &field),
            format!("[protocol] {field}: {message}"),
        )
    })?;
    if p.push == PushMode::Center {
        let w = p.push_width.unwrap_or(0.0);
        if w > o.width {
            return Err(invalid(
                file,
                line_of(text, "protocol", "push_width"),
                format!(
                    "[protocol] push_width = {w} m exceeds the object width {} m",
                    o.width
                ),
            ));
        }
    }
    if m.mesh[0] == 0 || m.mesh[1] == 0 {
        return Err(invalid(
            file,
            line_of(text, "model", "mesh"),
            format!("[model] mesh divisions must be >= 1, got {:?}", m.mesh),
        ));
    }
    if !(m.c3 > 0.0 && m.c3.is_finite()) {
        return Err(invalid(
            file,
            line_of(text, "model", "c3"),
            format!("[model] c3 must be > 0 Pa s, got {}", m.c3),
        ));
    }
    Ok(())
}

fn check_force(
    t: &[f64],
    f: &[f64],
    file: &str,
    line: &dyn Fn(usize) -> usize,
) -> Result<(), ExperimentError> {
    if t.len() < 3 {
        return Err(invalid(
            file,
            0,
            format!("needs at least 3 samples (t,force), got {}", t.len()),
        ));
    }
    for i in 0..t.len() {
        if !t[i].is_finite() {
            return Err(invalid(
                file,
                line(i),
                format!("t = {} is not a finite number (s)", t[i]),
            ));
        }
        if !f[i].is_finite() {
            return Err(invalid(
                file,
                line(i),
                format!("force = {} is not a finite number (N)", f[i]),
            ));
        }
        if t[i] < 0.0 {
            return Err(invalid(
                file,
                line(i),
                format!(
                    "t = {} s is negative (time starts at the push, t = 0)",
                    t[i]
                ),
            ));
        }
        if i > 0 && t[i] <= t[i - 1] {
            return Err(invalid(
                file,
                line(i),
                format!(
                    "time is not strictly increasing: t = {} s after t = {} s on the previous row",
                    t[i],
                    t[i - 1]
                ),
            ));
        }
    }
    Ok(())
}

fn check_markers(
    m: &[Marker],
    o: &ObjectSpec,
    file: &str,
    line: &dyn Fn(usize) -> usize,
) -> Result<(), ExperimentError> {
    if m.is_empty() {
        return Err(invalid(
            file,
            0,
            "no markers (need at least one row)".into(),
        ));
    }
    let tol = 1e-6 * o.width.max(o.height);
    for (i, mk) in m.iter().enumerate() {
        let all = [mk.x0, mk.held, mk.fin];
        let names = ["x0/y0", "x_held/y_held", "x_final/y_final"];
        for (p, name) in all.iter().zip(names) {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return Err(invalid(
                    file,
                    line(i),
                    format!("{name} = ({}, {}) is not finite (m)", p[0], p[1]),
                ));
            }
        }
        let [x, y] = mk.x0;
        if x < -tol || x > o.width + tol || y < -tol || y > o.height + tol {
            return Err(invalid(
                file,
                line(i),
                format!(
                    "marker at ({x}, {y}) m lies outside the object [0, {}] x [0, {}] m (origin at the bottom-left corner of the face, y up)",
                    o.width, o.height
                ),
            ));
        }
    }
    Ok(())
}

/// A parsed CSV: rows of the requested columns, with their line numbers.
fn read_csv(
    text: &str,
    file: &str,
    columns: &[&str],
) -> Result<(Vec<Vec<f64>>, Vec<usize>), ExperimentError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (hline, header) = lines.next().ok_or_else(|| {
        invalid(
            file,
            0,
            format!("empty file (expected the header {})", columns.join(",")),
        )
    })?;
    let names: Vec<&str> = header.split(',').map(|s| s.trim()).collect();
    let mut idx = Vec::new();
    for c in columns {
        match names.iter().position(|n| n == c) {
            Some(k) => idx.push(k),
            None => {
                return Err(invalid(
                    file,
                    hline,
                    format!(
                        "missing column '{c}' in the header '{header}' (expected {})",
                        columns.join(",")
                    ),
                ))
            }
        }
    }
    let mut rows = Vec::new();
    let mut line_nos = Vec::new();
    for (ln, l) in lines {
        let cells: Vec<&str> = l.split(',').map(|s| s.trim()).collect();
        if cells.len() != names.len() {
            return Err(invalid(
                file,
                ln,
                format!("{} fields, the header has {}", cells.len(), names.len()),
            ));
        }
        let mut row = Vec::with_capacity(columns.len());
        for (c, &k) in columns.iter().zip(&idx) {
            let v: f64 = cells[k].parse().map_err(|_| {
                invalid(
                    file,
                    ln,
                    format!("column '{c}': '{}' is not a number", cells[k]),
                )
            })?;
            if !v.is_finite() {
                return Err(invalid(
                    file,
                    ln,
                    format!("column '{c}': {v} is not a finite number"),
                ));
            }
            row.push(v);
        }
        rows.push(row);
        line_nos.push(ln);
    }
    Ok((rows, line_nos))
}

fn read_text(path: &Path) -> Result<String, ExperimentError> {
    std::fs::read_to_string(path).map_err(|source| ExperimentError::Io {
        file: path.display().to_string(),
        source,
    })
}

/// Reads and validates an experiment folder.
pub fn load_experiment(dir: &Path) -> Result<Experiment, ExperimentError> {
    let toml_path = dir.join("experiment.toml");
    let tfile = toml_path.display().to_string();
    let text = read_text(&toml_path)?;
    let cfg: ExperimentToml = toml::from_str(&text)
        .map_err(|e| invalid(&tfile, 0, e.to_string().trim_end().to_string()))?;
    validate_meta(&cfg.object, &cfg.protocol, &cfg.model, &tfile, &text)?;

    let fpath = dir.join("force.csv");
    let ffile = fpath.display().to_string();
    let (rows, flines) = read_csv(&read_text(&fpath)?, &ffile, &["t", "force"])?;
    let t: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let force: Vec<f64> = rows.iter().map(|r| r[1]).collect();
    check_force(&t, &force, &ffile, &|i| flines[i])?;
    let t_rel = cfg.protocol.t_release();
    if t[0] > 0.05 * t_rel {
        return Err(invalid(
            &ffile,
            flines[0],
            format!(
                "the first sample is at t = {} s; force.csv must cover the push from t = 0",
                t[0]
            ),
        ));
    }

    let mpath = dir.join("markers.csv");
    let mfile = mpath.display().to_string();
    let (rows, mlines) = read_csv(
        &read_text(&mpath)?,
        &mfile,
        &["x0", "y0", "x_held", "y_held", "x_final", "y_final"],
    )?;
    let markers: Vec<Marker> = rows
        .iter()
        .map(|r| Marker {
            x0: [r[0], r[1]],
            held: [r[2], r[3]],
            fin: [r[4], r[5]],
        })
        .collect();
    check_markers(&markers, &cfg.object, &mfile, &|i| mlines[i])?;

    let name = cfg.name.clone().unwrap_or_else(|| {
        dir.file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "experiment".into())
    });
    Ok(Experiment {
        name,
        description: cfg.description,
        object: cfg.object,
        protocol: cfg.protocol,
        model: cfg.model,
        t,
        force,
        markers,
        provenance: cfg.provenance,
        dir: dir.display().to_string(),
    })
}

/// Writes `bytes` to `dir/name` atomically (temp file in the same folder + rename).
pub(crate) fn write_atomic(
    dir: &Path,
    name: &str,
    bytes: &[u8],
) -> Result<PathBuf, ExperimentError> {
    let path = dir.join(name);
    crate::output::atomic::write_file_atomic(&path, bytes).map_err(|e| ExperimentError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    Ok(path)
}

/// The experiment.toml text of an experiment.
pub fn experiment_toml(exp: &Experiment) -> String {
    let cfg = ExperimentToml {
        name: Some(exp.name.clone()),
        description: exp.description.clone(),
        object: exp.object,
        protocol: exp.protocol.clone(),
        model: exp.model,
        provenance: exp.provenance.clone(),
    };
    let body = toml::to_string(&cfg).unwrap_or_default();
    format!(
        "# rheograsp experiment (SI units: m, kg, s, N, Pa s). force.csv: t (s), force (N, bottom, compressive +);\n\
         # markers.csv: x0,y0,x_held,y_held,x_final,y_final (m, origin at the bottom-left corner of the face, y up).\n{body}"
    )
}

/// Writes an experiment folder (experiment.toml, force.csv, markers.csv),
/// each file whole or not at all. Numbers are written in shortest
/// round-trip form.
pub fn write_experiment(dir: &Path, exp: &Experiment) -> Result<Vec<PathBuf>, ExperimentError> {
    std::fs::create_dir_all(dir).map_err(|e| ExperimentError::Write {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let mut out = Vec::new();
    out.push(write_atomic(
        dir,
        "experiment.toml",
        experiment_toml(exp).as_bytes(),
    )?);
    let mut csv = String::from("t,force\n");
    for (t, f) in exp.t.iter().zip(&exp.force) {
        csv.push_str(&format!("{t},{f:e}\n"));
    }
    out.push(write_atomic(dir, "force.csv", csv.as_bytes())?);
    let mut csv = String::from("x0,y0,x_held,y_held,x_final,y_final\n");
    for m in &exp.markers {
        csv.push_str(&format!(
            "{:e},{:e},{:e},{:e},{:e},{:e}\n",
            m.x0[0], m.x0[1], m.held[0], m.held[1], m.fin[0], m.fin[1]
        ));
    }
    out.push(write_atomic(dir, "markers.csv", csv.as_bytes())?);
    Ok(out)
}
