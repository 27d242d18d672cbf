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

fn cmd_trial(file: PathBuf, out: PathBuf, quiet: bool) -> Result<()> {
    let trial = load_trial(&file)?;
    let mut progress = LazyProgress::new(quiet);
    let run = run_trial(&trial, |f| progress.update(f))?;
    progress.finish();
    let written = write_outputs(&out, &trial, &run)?;
    let r = &run.result;
    println!(
        "trial '{}': {} nodes, {} elements, {} steps in {:.3} s",
        trial.config.name,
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
    for p in written {
        println!("  {}", p.display());
    }
    Ok(())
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
        t.config.object.mesh = [nx, ny];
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

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Trial { file, out, quiet } => cmd_trial(file, out, quiet),
        Command::Materials => cmd_materials(),
        Command::Bench {
            trial,
            meshes,
            repeat,
            integrator,
        } => cmd_bench(trial, meshes, repeat, integrator),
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
