//! Synthetic experiments from simulated trials: the FE protocol trial of a
//! known material, its bottom force sampled over push and hold, markers on a
//! grid with their held and final positions interpolated from the FE
//! displacement, plus Gaussian noise — so the estimation can be exercised
//! without a laboratory.

use super::experiment::{Experiment, Marker, ModelSpec, ObjectSpec};
use super::fields::Interpolator;
use crate::trial::config::{ObjectShape, ResolvedTrial};
use crate::trial::output::build_model;
use crate::trial::protocol::run_protocol;
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// Errors of [`synthesize`].
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error("synth option '{field}': {message}")]
    Option {
        field: &'static str,
        message: String,
    },
    #[error("{file}: {message}")]
    Trial { file: String, message: String },
}

/// Options of [`synthesize`].
#[derive(Debug, Clone, PartialEq)]
pub struct SynthOptions {
    /// Standard deviation of the Gaussian noise on every force sample (N), ≥ 0. Default 0.
    pub noise_force: f64,
    /// Standard deviation of the Gaussian noise on every marker coordinate
    /// (initial, held and final, independently) (m), ≥ 0. Default 0.
    pub noise_markers: f64,
    /// Seed of the noise generator (StdRng). Default 1.
    pub seed: u64,
    /// Marker grid [nx, ny], each ≥ 1: marker (i, j) at
    /// (W (i + ½)/nx, H (j + ½)/ny). Default [5, 5].
    pub markers: [usize; 2],
    /// Interval between force samples (s), > 0. Default: the trial's
    /// `[output] sample_interval`.
    pub force_interval: Option<f64>,
    /// Recovery time before the final photo (s), ≥ 0. Default: the trial's t_recover.
    pub t_recover: Option<f64>,
    /// Experiment name. Default: the trial's name.
    pub name: Option<String>,
}

impl Default for SynthOptions {
    fn default() -> Self {
        Self {
            noise_force: 0.0,
            noise_markers: 0.0,
            seed: 1,
            markers: [5, 5],
            force_interval: None,
            t_recover: None,
            name: None,
        }
    }
}

impl SynthOptions {
    pub fn validate(&self) -> Result<(), SynthError> {
        let bad = |field, message: String| Err(SynthError::Option { field, message });
        if !(self.noise_force >= 0.0 && self.noise_force.is_finite()) {
            return bad(
                "noise_force",
                format!("must be >= 0 N, got {}", self.noise_force),
            );
        }
        if !(self.noise_markers >= 0.0 && self.noise_markers.is_finite()) {
            return bad(
                "noise_markers",
                format!("must be >= 0 m, got {}", self.noise_markers),
            );
        }
        if self.markers[0] == 0 || self.markers[1] == 0 {
            return bad(
                "markers",
                format!("grid must be at least 1x1, got {:?}", self.markers),
            );
        }
        if let Some(dt) = self.force_interval {
            if !(dt > 0.0 && dt.is_finite()) {
                return bad("force_interval", format!("must be > 0 s, got {dt}"));
            }
        }
        if let Some(t) = self.t_recover {
            if !(t >= 0.0 && t.is_finite()) {
                return bad("t_recover", format!("must be >= 0 s, got {t}"));
            }
        }
        Ok(())
    }
}

/// Parses a marker grid "NxM" (e.g. "5x5").
pub fn parse_grid(s: &str) -> Result<[usize; 2], SynthError> {
    let bad = || SynthError::Option {
        field: "markers",
        message: format!("'{s}' is not a grid NxM with N, M >= 1 (e.g. 5x5)"),
    };
    let (a, b) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let nx: usize = a.trim().parse().map_err(|_| bad())?;
    let ny: usize = b.trim().parse().map_err(|_| bad())?;
    if nx == 0 || ny == 0 {
        return Err(bad());
    }
    Ok([nx, ny])
}

/// Simulates the trial (its own integrator settings) and returns the
/// synthetic experiment (force over push and hold, markers).
pub fn synthesize(trial: &ResolvedTrial, opts: &SynthOptions) -> Result<Experiment, SynthError> {
    opts.validate()?;
    let terr = |message: String| SynthError::Trial {
        file: trial.file.clone(),
        message,
    };
    let c = &trial.config;
    if c.object.shape != ObjectShape::Rectangle {
        return Err(terr(
            "synth needs a rectangle object (experiments are W x H blocks)".into(),
        ));
    }
    let width = c.object.width.unwrap_or_default();
    let height = c.object.height.unwrap_or_default();
    let model = build_model(trial).map_err(|e| terr(e.to_string()))?;
    let mut spec = c.protocol.clone();
    if let Some(t) = opts.t_recover {
        spec.t_recover = t;
    }
    let interval = opts.force_interval.unwrap_or(c.output.sample_interval);
    let r = run_protocol(&model, &spec, &c.integrator, interval, &[], |_| {})
        .map_err(|e| terr(format!("simulation failed: {e}")))?;
    let shape = |name: &str| {
        r.shapes
            .iter()
            .find(|s| s.0 == name)
            .map(|s| s.2.clone())
            .ok_or_else(|| terr(format!("the simulation produced no '{name}' shape")))
    };
    let held = shape("held")?;
    let fin = shape("final")?;
    let disp = |pos: &[nalgebra::SVector<f64, 2>]| -> Vec<f64> {
        pos.iter()
            .zip(&model.mesh.nodes)
            .flat_map(|(p, x)| [p[0] - x[0], p[1] - x[1]])
            .collect()
    };
    let [nx, ny] = opts.markers;
    let pts: Vec<[f64; 2]> = (0..ny)
        .flat_map(|j| {
            (0..nx).map(move |i| {
                [
                    width * (i as f64 + 0.5) / nx as f64,
                    height * (j as f64 + 0.5) / ny as f64,
                ]
            })
        })
        .collect();
    let interp = Interpolator::new(&model, &pts).map_err(|e| terr(e.to_string()))?;
    let uh = interp.eval(&disp(&held));
    let uf = interp.eval(&disp(&fin));

    let mut rng = StdRng::seed_from_u64(opts.seed);
    let nf = Normal::new(0.0, opts.noise_force).map_err(|e| SynthError::Option {
        field: "noise_force",
        message: e.to_string(),
    })?;
    let nm = Normal::new(0.0, opts.noise_markers).map_err(|e| SynthError::Option {
        field: "noise_markers",
        message: e.to_string(),
    })?;
    let t_rel = spec.t_release();
    let mut t = Vec::new();
    let mut force = Vec::new();
    for (&ti, &fi) in r.t.iter().zip(&r.bottom_force) {
        if ti <= t_rel + 1e-9 {
            t.push(ti);
            force.push(fi + nf.sample(&mut rng));
        }
    }
    let mut markers = Vec::with_capacity(pts.len());
    for (k, p) in pts.iter().enumerate() {
        let mut noisy = |v: [f64; 2]| [v[0] + nm.sample(&mut rng), v[1] + nm.sample(&mut rng)];
        markers.push(Marker {
            x0: noisy(*p),
            held: noisy([p[0] + uh[k][0], p[1] + uh[k][1]]),
            fin: noisy([p[0] + uf[k][0], p[1] + uf[k][1]]),
        });
    }
    let m = &trial.material;
    let mut prov = toml::Table::new();
    prov.insert("generator".into(), "rheograsp synth".into());
    prov.insert("trial".into(), trial.file.clone().into());
    prov.insert("material".into(), trial.material_name.clone().into());
    for (k, v) in [
        ("gamma", m.gamma),
        ("E1", m.E1),
        ("E2", m.E2),
        ("c1", m.c1),
        ("c2", m.c2),
        ("c3", m.c3),
        ("alpha1", m.alpha1),
        ("alpha2", m.alpha2),
        ("noise_force", opts.noise_force),
        ("noise_markers", opts.noise_markers),
        ("force_interval", interval),
    ] {
        prov.insert(k.into(), v.into());
    }
    prov.insert("seed".into(), (opts.seed as i64).into());
    prov.insert(
        "markers".into(),
        toml::Value::Array(vec![(nx as i64).into(), (ny as i64).into()]),
    );
    prov.insert("residual_top_center".into(), r.residual_top_center.into());
    let exp = Experiment {
        name: opts.name.clone().unwrap_or_else(|| c.name.clone()),
        description: format!(
            "Synthetic experiment from trial '{}' (material {}), Gaussian noise sigma {} N on force, {} m on marker coordinates, seed {}.",
            c.name, trial.material_name, opts.noise_force, opts.noise_markers, opts.seed
        ),
        object: ObjectSpec {
            width,
            height,
            thickness: c.object.thickness,
            mass: c.object.mass,
        },
        protocol: spec,
        model: ModelSpec {
            mesh: c.object.divisions_2d().map_err(|message| SynthError::Trial {
                file: trial.file.clone(),
                message: format!("object.mesh: {message}"),
            })?,
            c3: m.c3,
        },
        t,
        force,
        markers,
        provenance: Some(prov),
        dir: String::new(),
    };
    exp.validate()
        .map_err(|e| terr(format!("synthetic experiment invalid: {e}")))?;
    Ok(exp)
}
