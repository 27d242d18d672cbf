//! The `rheograsp` command line: raw arguments, then a resolved
//! configuration, then the run. Errors are reported with their cause chain
//! and a non-zero exit code.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use rheograsp::material::MaterialPresets;
use rheograsp::trial::config::load_trial;
use rheograsp::trial::output::{run_trial, write_outputs};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Parser, Debug)]
#[command(
    name = "rheograsp",
    version,
    about = "Rheological food objects as FE models (Wang 2010)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a push-hold-release trial described by a TOML file.
    Trial {
        /// Trial file (see config/trials/).
        file: PathBuf,
        /// Output folder (created if missing).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// List the material presets.
    Materials,
    /// Fit material parameters to a compression experiment (thesis 5.2).
    Estimate {
        /// Experiment folder (experiment.toml, force.csv, markers.csv).
        experiment: PathBuf,
        /// Output folder: preset TOML, report.json, pictures.
        #[arg(long, default_value = "out/estimate")]
        out: PathBuf,
        /// Step-3 force model: "calc" (Eqs. 5.4, 5.5) or "sim" (iterated FE simulation).
        #[arg(long, default_value = "calc", value_parser = ["calc", "sim"])]
        method: String,
        /// "sum-c" (Σc from the final shape, Eq. 5.2) or "none" (6.3.4).
        #[arg(long, default_value = "none", value_parser = ["sum-c", "none"])]
        constraint: String,
        /// Also fit c_unload to the final shape (dual moduli, Eqs. 5.6, 5.7).
        #[arg(long)]
        dual: bool,
        /// Use at most this many of the start points.
        #[arg(long)]
        starts: Option<usize>,
        /// Name of the written preset.
        #[arg(long, default_value = "estimated")]
        name: String,
        /// Largest step of the simulation-based fit (s).
        #[arg(long, default_value_t = 0.2)]
        sim_dt: f64,
    },
    /// Write a synthetic experiment folder from a simulated trial.
    Synth {
        /// Trial file.
        trial: PathBuf,
        /// Experiment folder to write.
        #[arg(long)]
        out: PathBuf,
        /// Standard deviation of Gaussian noise on the force (N).
        #[arg(long, default_value_t = 0.0)]
        noise_force: f64,
        /// Standard deviation of Gaussian noise on marker coordinates (m).
        #[arg(long, default_value_t = 0.0)]
        noise_markers: f64,
        /// Random seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Marker grid NXxNY.
        #[arg(long, default_value = "5x5")]
        markers: String,
        /// Force sampling interval (s); default: the trial's sample interval.
        #[arg(long)]
        force_interval: Option<f64>,
        /// Recovery time before the final photo (s); default: the trial's.
        #[arg(long)]
        t_recover: Option<f64>,
        /// Experiment name.
        #[arg(long)]
        name: Option<String>,
    },
    /// Run a scene with instruments and/or layers (config/scenes/*.toml).
    Scene {
        /// Scene file.
        file: PathBuf,
        /// Output folder (created if missing).
        #[arg(long, default_value = "out/scene")]
        out: PathBuf,
    },
    /// Run a strain-measure study (push-and-roll, displacement or force sweep; config/trials3d/).
    Study {
        /// Study file.
        file: PathBuf,
        /// Output folder (created if missing).
        #[arg(long, default_value = "out/study")]
        out: PathBuf,
    },
    /// Print speed figures of the reference trials.
    Bench {
        /// Trial file to time (default: the shipped sweets material 1 dual-moduli trial).
        #[arg(long)]
        trial: Option<PathBuf>,
        /// Meshes to time, as NXxNY.
        #[arg(long, value_delimiter = ',', default_value = "4x4,8x8,16x16")]
        meshes: Vec<String>,
        /// Repetitions per mesh (the median is printed).
        #[arg(long, default_value_t = 5)]
        repeat: usize,
        /// Integrator ("implicit" or "rk4").
        #[arg(long, default_value = "implicit")]
        integrator: String,
        /// Skip the parameter-estimation timings.
        #[arg(long)]
        no_estimate: bool,
        /// Skip the contact-scene timings.
        #[arg(long)]
        no_contact: bool,
        /// Also time the 3D sweets slab (12x4x18 cells, 5184 tetrahedra) with
        /// the Cauchy, co-rotational and Green strain (about 1.5 min).
        #[arg(long)]
        fem3d: bool,
        /// Also time rapier's FEM soft body on the same 3D slab and scene
        /// (build with `--features rapier-compare`); value = its step (s).
        #[arg(long)]
        rapier: Option<f64>,
    },
}

/// A progress bar on stderr that appears only once a run has taken > 1 s.
struct LazyProgress {
    start: Instant,
    bar: Option<ProgressBar>,
    quiet: bool,
}

impl LazyProgress {
    fn new(quiet: bool) -> Self {
        Self {
            start: Instant::now(),
            bar: None,
            quiet,
        }
    }

    fn update(&mut self, frac: f64) {
        if self.quiet {
            return;
        }
        if self.bar.is_none() && self.start.elapsed() > Duration::from_secs(1) {
            let bar = ProgressBar::new(1000);
            bar.set_style(
                ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {percent}% (eta {eta})")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            self.bar = Some(bar);
        }
        if let Some(b) = &self.bar {
            b.set_position((frac * 1000.0) as u64);
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

fn report_run<const D: usize>(
    trial: &rheograsp::trial::ResolvedTrial,
    run: &rheograsp::trial::output::TrialRun<D>,
    out: &std::path::Path,
) -> Result<()> {
    let written = write_outputs(out, trial, run)?;
    let r = &run.result;
    println!(
        "trial '{}' ({}D, {:?} strain): {} nodes, {} elements, {} steps in {:.3} s",
        trial.config.name,
        D,
        trial.model_options.strain,
        run.model.mesh.n_nodes(),
        run.model.mesh.n_elements(),
        r.steps,
        run.wall_time
    );
    println!(
        "peak bottom force {:.4} N, at end of hold {:.4} N, residual top-centre dent {:.4} mm",
        r.peak_bottom_force,
        r.bottom_force_end_of_hold,
        r.residual_top_center * 1e3
    );
    println!("wrote:");
    for p in written
        .iter()
        .filter(|p| p.extension().is_none_or(|e| e != "vtu"))
    {
        println!("  {}", p.display());
    }
    let n_vtu = written
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "vtu"))
        .count();
    println!(
        "  {} ({} .vtu snapshots)",
        out.join("shapes/").display(),
        n_vtu
    );
    Ok(())
}

fn cmd_trial(file: PathBuf, out: PathBuf, quiet: bool) -> Result<()> {
    let trial = load_trial(&file)?;
    let mut progress = LazyProgress::new(quiet);
    if trial.config.object.dimension == 3 {
        let run = rheograsp::trial::output::run_trial_3d(&trial, |f| progress.update(f))?;
        progress.finish();
        report_run(&trial, &run, &out)
    } else {
        let run = run_trial(&trial, |f| progress.update(f))?;
        progress.finish();
        report_run(&trial, &run, &out)
    }
}

fn cmd_materials() -> Result<()> {
    use std::io::Write;
    let presets = MaterialPresets::shipped();
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "{:<22} {:>7} {:>11} {:>11} {:>11} {:>11} {:>7} {:>11} {:>11}  source",
        "name", "gamma", "E1 [Pa]", "E2 [Pa]", "c1 [Pa s]", "c2 [Pa s]", "c3", "alpha1", "alpha2"
    )?;
    for p in presets.presets.values() {
        let m = &p.params;
        writeln!(
            out,
            "{:<22} {:>7.4} {:>11.4e} {:>11.4e} {:>11.4e} {:>11.4e} {:>7.1} {:>11.4e} {:>11.4e}  {}",
            p.name, m.gamma, m.E1, m.E2, m.c1, m.c2, m.c3, m.alpha1, m.alpha2, p.source
        )?;
    }
    Ok(())
}

fn default_trial_path() -> PathBuf {
    let local = PathBuf::from("config/trials/sweets-1-dual.toml");
    if local.exists() {
        local
    } else {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/trials/sweets-1-dual.toml")
    }
}

fn cmd_bench(
    trial: Option<PathBuf>,
    meshes: Vec<String>,
    repeat: usize,
    integrator: String,
) -> Result<()> {
    let path = trial.unwrap_or_else(default_trial_path);
    let mut base = load_trial(&path)?;
    base.config.integrator.name = match integrator.as_str() {
        "implicit" => rheograsp::trial::config::IntegratorKind::Implicit,
        "rk4" => rheograsp::trial::config::IntegratorKind::Rk4,
        other => anyhow::bail!("--integrator: expected \"implicit\" or \"rk4\", got \"{other}\""),
    };
    let total = base.config.protocol.total_time();
    println!(
        "bench: {} ({}), simulated time {:.2} s, integrator {}, median of {} runs, one thread",
        base.config.name,
        path.display(),
        total,
        integrator,
        repeat.max(1)
    );
    println!(
        "{:>8} {:>7} {:>9} {:>8} {:>12} {:>14} {:>14}",
        "mesh", "nodes", "elements", "steps", "wall [ms]", "x real time", "peak F [N]"
    );
    for spec in meshes {
        let (nx, ny) = spec
            .split_once('x')
            .and_then(|(a, b)| Some((a.parse::<usize>().ok()?, b.parse::<usize>().ok()?)))
            .with_context(|| format!("--meshes: expected NXxNY such as 4x4, got \"{spec}\""))?;
        let mut t = base.clone();
        t.config.object.mesh = Some(vec![nx, ny]);
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..repeat.max(1) {
            let run = run_trial(&t, |_| {})?;
            times.push(run.wall_time);
            last = Some(run);
        }
        times.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let med = times[times.len() / 2];
        let run = last.expect("at least one run");
        println!(
            "{:>8} {:>7} {:>9} {:>8} {:>12.2} {:>14.0} {:>14.5}",
            spec,
            run.model.mesh.n_nodes(),
            run.model.mesh.n_elements(),
            run.result.steps,
            med * 1e3,
            total / med,
            run.result.peak_bottom_force
        );
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn cmd_estimate(
    experiment: PathBuf,
    out: PathBuf,
    method: String,
    constraint: String,
    dual: bool,
    starts: Option<usize>,
    name: String,
    sim_dt: f64,
) -> Result<()> {
    use rheograsp::estimate::{estimate, experiment::load_experiment, write_estimate_outputs};
    use rheograsp::estimate::{Constraint, EstimateOptions, ForceMethod};
    let opts = EstimateOptions {
        method: if method == "sim" {
            ForceMethod::Sim
        } else {
            ForceMethod::Calc
        },
        constraint: if constraint == "sum-c" {
            Constraint::SumC
        } else {
            Constraint::None
        },
        dual,
        max_starts: starts,
        preset_name: name,
        sim_dt,
        ..EstimateOptions::default()
    };
    opts.validate()?;
    let exp = load_experiment(&experiment)?;
    let report = estimate(&exp, &opts)?;
    let written = write_estimate_outputs(&out, &report)?;
    let e = &report.estimate;
    println!(
        "estimate ({method}, constraint {constraint}{}) in {:.3} s:",
        if dual { ", dual moduli" } else { "" },
        report.wall_time
    );
    println!(
        "  gamma {:.4}  E1 {:.4e} Pa  E2 {:.4e} Pa  c1 {:.4e} Pa s  c2 {:.4e} Pa s  c3 {:.1} Pa s",
        e.gamma, e.E1, e.E2, e.c1, e.c2, e.c3
    );
    println!(
        "  alpha1 {:.4e}  alpha2 {:.4e}  sum_c {:.4e} Pa s",
        e.alpha1, e.alpha2, e.sum_c
    );
    if let Some(f) = report.fit.get("force_rms") {
        println!("  force rms {f} N");
    }
    if let Some(f) = report.fit.get("top_residual_rel_error") {
        println!("  final-shape top residual relative error {f}");
    }
    println!("wrote:");
    for p in written {
        println!("  {}", p.display());
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn cmd_synth(
    trial: PathBuf,
    out: PathBuf,
    noise_force: f64,
    noise_markers: f64,
    seed: u64,
    markers: String,
    force_interval: Option<f64>,
    t_recover: Option<f64>,
    name: Option<String>,
) -> Result<()> {
    use rheograsp::estimate::experiment::write_experiment;
    use rheograsp::estimate::synth::{parse_grid, synthesize, SynthOptions};
    let opts = SynthOptions {
        noise_force,
        noise_markers,
        seed,
        markers: parse_grid(&markers).context("--markers")?,
        force_interval,
        t_recover,
        name,
    };
    opts.validate()?;
    let t = load_trial(&trial)?;
    let exp = synthesize(&t, &opts)?;
    let written = write_experiment(&out, &exp)?;
    println!(
        "synthetic experiment from {} (seed {seed}):",
        trial.display()
    );
    for p in written {
        println!("  {}", p.display());
    }
    Ok(())
}

fn bench_estimate() -> Result<()> {
    let b = rheograsp::estimate::bench::run_bench(true, 3)?;
    println!("parameter estimation (synthetic clay red-08 experiment, 4x4):");
    println!(
        "  gamma estimation: {:.1} ms for the starts 0.15, 0.25, 0.35 ({:?} iterations)",
        b.gamma_seconds * 1e3,
        b.gamma_iterations
    );
    println!(
        "  calculation-based fit: {:.2} ms per start ({:?} iterations)",
        b.calc_ms_per_start, b.calc_iterations
    );
    if let Some(s) = b.sim_seconds_per_start {
        println!(
            "  simulation-based fit of four parameters: {:.2} s per start ({} iterations)",
            s,
            b.sim_iterations.unwrap_or(0)
        );
    }
    Ok(())
}

fn cmd_scene(file: PathBuf, out: PathBuf) -> Result<()> {
    use rheograsp::scene::run3d::{is_scene3d_file, run_scene3d_file, write_scene3d_outputs};
    let start = Instant::now();
    let written = if is_scene3d_file(&file)? {
        let run = run_scene3d_file(&file)?;
        write_scene3d_outputs(&out, &run)?
    } else {
        let run = rheograsp::scene::run_scene_file(&file)?;
        rheograsp::scene::write_scene_outputs(&out, &run)?
    };
    println!(
        "scene {} done in {:.3} s; wrote:",
        file.display(),
        start.elapsed().as_secs_f64()
    );
    for p in written {
        println!("  {}", p.display());
    }
    Ok(())
}

fn bench_fem3d() -> Result<()> {
    use rheograsp::fem::StrainMeasure;
    use rheograsp::scenario::study::bench_3d_slab;
    println!("3D sweets material 1 slab, full protocol (250.93 s simulated), one thread:");
    println!(
        "{:>14} {:>6} {:>7} {:>7} {:>10} {:>12} {:>12} {:>14}",
        "strain",
        "tets",
        "nodes",
        "steps",
        "wall [s]",
        "x real time",
        "peak F [N]",
        "peak RSS [MB]"
    );
    for strain in [
        StrainMeasure::Cauchy,
        StrainMeasure::Corotational,
        StrainMeasure::Green,
    ] {
        let b = bench_3d_slab(strain, [12, 4, 18], None)?;
        println!(
            "{:>14} {:>6} {:>7} {:>7} {:>10.2} {:>12.1} {:>12.4} {:>14}",
            strain.name(),
            b.tetrahedra,
            b.nodes,
            b.steps,
            b.wall,
            b.realtime_factor,
            b.peak_bottom_force,
            b.peak_rss_kib
                .map(|k| format!("{:.0}", k as f64 / 1024.0))
                .unwrap_or_else(|| "n/a".into())
        );
    }
    Ok(())
}

#[cfg(feature = "rapier-compare")]
fn bench_rapier(dt: f64) -> Result<()> {
    let f = rheograsp::compare::rapier_slab_benchmark([12, 4, 18], dt)?;
    println!(
        "rapier3d-f64 soft body (co-rotational, elastic E = E1 + E2), same slab: {} tets, {} steps of {} s, {:.2} s wall = {:.2}x real time, peak RSS {} MB",
        f.tets,
        f.steps,
        f.dt,
        f.wall_s,
        f.realtime_factor,
        f.peak_rss_kib.map(|k| format!("{:.0}", k as f64 / 1024.0)).unwrap_or_else(|| "n/a".into())
    );
    println!("  notes: {}", f.notes);
    Ok(())
}

#[cfg(not(feature = "rapier-compare"))]
fn bench_rapier(_dt: f64) -> Result<()> {
    anyhow::bail!("--rapier: this binary was built without the rapier comparison; rebuild with `cargo run --release --features rapier-compare -- bench --rapier 0.01`")
}

fn bench_contact() -> Result<()> {
    let local = PathBuf::from("config/scenes");
    let dir = if local.exists() {
        local
    } else {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/scenes")
    };
    let b = rheograsp::scene::contact_benchmark(&dir)?;
    println!("contact scenes ({}):", dir.display());
    println!(
        "  Fig. 4.5 semicircle, {} nodes: {:.2} s simulated in {:.3} s wall = {:.0}x real time",
        b.fig45_nodes, b.fig45_simulated, b.fig45_wall, b.fig45_realtime_factor
    );
    println!(
        "  Fig. 4.5 World::step during the hold ({} nodes in contact, no contact changes): {:.1} us",
        b.world_step_contacts,
        b.world_step_wall * 1e6
    );
    println!(
        "  Fig. 4.9 remeshing step: {:.3} ms ({} -> {} nodes)",
        b.remesh_wall * 1e3,
        b.remesh_nodes_before,
        b.remesh_nodes_after
    );
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Trial { file, out, quiet } => cmd_trial(file, out, quiet),
        Command::Materials => cmd_materials(),
        Command::Estimate {
            experiment,
            out,
            method,
            constraint,
            dual,
            starts,
            name,
            sim_dt,
        } => cmd_estimate(
            experiment, out, method, constraint, dual, starts, name, sim_dt,
        ),
        Command::Synth {
            trial,
            out,
            noise_force,
            noise_markers,
            seed,
            markers,
            force_interval,
            t_recover,
            name,
        } => cmd_synth(
            trial,
            out,
            noise_force,
            noise_markers,
            seed,
            markers,
            force_interval,
            t_recover,
            name,
        ),
        Command::Bench {
            trial,
            meshes,
            repeat,
            integrator,
            no_estimate,
            no_contact,
            fem3d,
            rapier,
        } => {
            cmd_bench(trial, meshes, repeat, integrator)?;
            if fem3d {
                bench_fem3d()?;
            }
            if let Some(dt) = rapier {
                bench_rapier(dt)?;
            }
            if !no_estimate {
                bench_estimate()?;
            }
            if !no_contact {
                bench_contact()?;
            }
            Ok(())
        }
        Command::Scene { file, out } => cmd_scene(file, out),
        Command::Study { file, out } => {
            let (summary, written) = rheograsp::trial::study::run_study_file(&file, &out)?;
            println!("{}", serde_json::to_string_pretty(&summary)?);
            println!("wrote:");
            for p in written {
                println!("  {}", p.display());
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // a closed pipe (e.g. `rheograsp materials | head`) is not an error
            if e.chain().any(|c| {
                c.downcast_ref::<std::io::Error>()
                    .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            }) {
                return ExitCode::SUCCESS;
            }
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
