//! Parameter sweeps over one grasp trial: the cartesian product of listed
//! values, each set at a dotted path of the trial file
//! (`"scene.object.material"`, `"script[0].gripper.max_effort"`,
//! `"scene.friction.fingers"`, …), run in parallel on local threads, one
//! row per run in `results.csv`.
//!
//! Sweep file (TOML):
//!
//! ```toml
//! trial = "default.toml"           # relative to the sweep file
//! [parameters]                     # path = [values …], ≥ 1 value each
//! "scene.object.material" = ["sweets-1-dual", "sweets-2-dual"]
//! "script[0].gripper.position" = [0.016, 0.017]
//! ```
//!
//! Runs are numbered in row-major order of the parameters as listed (the
//! last parameter varies fastest). A shard `I/N` runs the indices
//! `i ≡ I (mod N)`, so `N` machines (a Slurm array, an indexed Kubernetes
//! Job) with `I = 0 … N − 1` cover the sweep once; their results.csv files
//! concatenate (without repeated headers) to the full table.

use super::config::GraspTrialConfig;
use super::error::GraspError;
use super::script::{resolve_trial, run_grasp};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use toml::Value;

/// A sweep file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    /// The grasp trial file, relative to the sweep file. Required.
    pub trial: PathBuf,
    /// Dotted path → list of values (order kept). At least one.
    pub parameters: toml::Table,
}

/// A loaded sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub file: String,
    pub trial_file: PathBuf,
    pub trial_text: Value,
    /// (path, values) in file order.
    pub parameters: Vec<(String, Vec<Value>)>,
}

/// One run's row.
#[derive(Debug, Clone)]
pub struct BatchRow {
    pub index: usize,
    pub values: Vec<Value>,
    /// Ok((peak_grip_force, held, max_slip, residual_dent, steps, wall_time)).
    pub result: Result<(f64, bool, f64, f64, usize, f64), String>,
}

impl Sweep {
    /// Number of runs.
    pub fn len(&self) -> usize {
        self.parameters.iter().map(|(_, v)| v.len()).product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The parameter values of run `index`.
    pub fn values(&self, index: usize) -> Vec<Value> {
        let mut rest = index;
        let mut out = vec![Value::Boolean(false); self.parameters.len()];
        for (k, (_, vals)) in self.parameters.iter().enumerate().rev() {
            out[k] = vals[rest % vals.len()].clone();
            rest /= vals.len();
        }
        out
    }
}

/// Reads a sweep file and its trial (as TOML text, checked by resolving
/// the first run).
pub fn load_sweep(path: &Path) -> Result<Sweep, GraspError> {
    let file = path.display().to_string();
    let cfg: SweepConfig = crate::file_error::load_toml(path)?;
    let trial_file = path.parent().unwrap_or(Path::new(".")).join(&cfg.trial);
    let tt = std::fs::read_to_string(&trial_file).map_err(|e| {
        GraspError::field(
            &file,
            "trial",
            format!("cannot read {}: {e}", trial_file.display()),
        )
    })?;
    let trial_text: Value = crate::file_error::parse_toml(&trial_file.display().to_string(), &tt)?;
    if cfg.parameters.is_empty() {
        return Err(GraspError::field(
            &file,
            "parameters",
            "needs at least one parameter",
        ));
    }
    let mut parameters = Vec::new();
    for (k, v) in cfg.parameters {
        let field = format!("parameters.\"{k}\"");
        let vals = match v {
            Value::Array(a) if !a.is_empty() => a,
            _ => {
                return Err(GraspError::field(
                    &file,
                    &field,
                    "expected a non-empty list of values",
                ))
            }
        };
        // the path must exist in the trial
        let mut probe = trial_text.clone();
        set_path(&mut probe, &k, vals[0].clone())
            .map_err(|m| GraspError::field(&file, &field, m))?;
        parameters.push((k, vals));
    }
    let sweep = Sweep {
        file,
        trial_file,
        trial_text,
        parameters,
    };
    // every value must give a valid trial
    for (k, (path, vals)) in sweep.parameters.iter().enumerate() {
        for (i, v) in vals.iter().enumerate() {
            let mut t = sweep.trial_text.clone();
            set_path(&mut t, path, v.clone()).expect("checked above");
            let _ = k;
            sweep.resolve_value(t).map_err(|e| {
                GraspError::field(
                    &sweep.file,
                    &format!("parameters.\"{path}\"[{i}]"),
                    e.to_string(),
                )
            })?;
        }
    }
    Ok(sweep)
}

impl Sweep {
    fn resolve_value(&self, v: Value) -> Result<super::script::GraspTrial, GraspError> {
        let tf = self.trial_file.display().to_string();
        let cfg: GraspTrialConfig = v.try_into().map_err(|e: toml::de::Error| {
            GraspError::File(crate::file_error::FileError::Parse {
                file: tf.clone(),
                message: e.to_string(),
            })
        })?;
        resolve_trial(cfg, &tf, self.trial_file.parent().unwrap_or(Path::new(".")))
    }
}

/// Sets `path` (`a.b[2].c`) in `root`; the parent tables must exist (the
/// last key may be new).
pub fn set_path(root: &mut Value, path: &str, value: Value) -> Result<(), String> {
    let mut cur = root;
    let parts: Vec<&str> = path.split('.').collect();
    for (pi, part) in parts.iter().enumerate() {
        let last = pi + 1 == parts.len();
        let (key, index) = match part.find('[') {
            Some(b) if part.ends_with(']') => {
                let i: usize = part[b + 1..part.len() - 1]
                    .parse()
                    .map_err(|_| format!("bad index in '{part}'"))?;
                (&part[..b], Some(i))
            }
            _ => (*part, None),
        };
        let table = cur
            .as_table_mut()
            .ok_or_else(|| format!("'{key}' is not inside a table"))?;
        if last && index.is_none() {
            table.insert(key.to_string(), value);
            return Ok(());
        }
        let next = table
            .get_mut(key)
            .ok_or_else(|| format!("the trial has no '{key}' (in '{path}')"))?;
        cur = match index {
            Some(i) => {
                let arr = next
                    .as_array_mut()
                    .ok_or_else(|| format!("'{key}' is not a list"))?;
                let n = arr.len();
                let item = arr
                    .get_mut(i)
                    .ok_or_else(|| format!("'{key}' has {n} entries, no [{i}]"))?;
                if last {
                    *item = value;
                    return Ok(());
                }
                item
            }
            None => next,
        };
    }
    Ok(())
}

/// Runs the runs of shard `shard = (I, N)` on `jobs` threads; rows sorted
/// by index.
pub fn run_sweep(sweep: &Sweep, jobs: usize, shard: (usize, usize)) -> Vec<BatchRow> {
    let (si, sn) = shard;
    let indices: Vec<usize> = (0..sweep.len()).filter(|i| i % sn == si).collect();
    let next = AtomicUsize::new(0);
    let rows = Mutex::new(Vec::with_capacity(indices.len()));
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1).min(indices.len().max(1)) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&index) = indices.get(k) else {
                    break;
                };
                let values = sweep.values(index);
                let mut t = sweep.trial_text.clone();
                for ((p, _), v) in sweep.parameters.iter().zip(&values) {
                    let _ = set_path(&mut t, p, v.clone());
                }
                let result = sweep
                    .resolve_value(t)
                    .and_then(|trial| run_grasp(&trial, &mut (), |_| {}))
                    .map(|r| {
                        (
                            r.peak_grip_force,
                            r.held,
                            r.max_slip,
                            r.residual_dent,
                            r.steps,
                            r.wall_time,
                        )
                    })
                    .map_err(|e| e.to_string());
                rows.lock().expect("no panics while locked").push(BatchRow {
                    index,
                    values,
                    result,
                });
            });
        }
    });
    let mut rows = rows.into_inner().expect("threads joined");
    rows.sort_by_key(|r| r.index);
    rows
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// results.csv: `index, <parameter> …, peak_grip_force, held, max_slip,
/// residual_dent, steps, wall_time, error`.
pub fn results_csv(sweep: &Sweep, rows: &[BatchRow], header: bool) -> String {
    let mut s = String::new();
    if header {
        s.push_str("index");
        for (p, _) in &sweep.parameters {
            s.push(',');
            s.push_str(&csv_field(p));
        }
        s.push_str(",peak_grip_force,held,max_slip,residual_dent,steps,wall_time,error\n");
    }
    for r in rows {
        s.push_str(&r.index.to_string());
        for v in &r.values {
            s.push(',');
            s.push_str(&csv_field(&value_text(v)));
        }
        match &r.result {
            Ok((g, h, sl, d, st, w)) => s.push_str(&format!(",{g},{h},{sl},{d},{st},{w},\n")),
            Err(e) => s.push_str(&format!(",,,,,,,{}\n", csv_field(e))),
        }
    }
    s
}
