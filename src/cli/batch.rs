//! `rheograsp batch SWEEP.toml --out DIR [--jobs N] [--shard I/N]`.

use anyhow::{bail, Result};
use clap::Args;
use rheograsp::grasp::batch::{load_sweep, results_csv, run_sweep, Sweep};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct BatchArgs {
    /// Sweep file (see config/grasp/sweep.toml).
    file: PathBuf,
    /// Output folder (created if missing); results go to DIR/results.csv.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Parallel runs (threads). Default: the available cores.
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only the runs with index % N == I (e.g. 0/4 … 3/4).
    #[arg(long)]
    shard: Option<String>,
}

pub struct BatchCommand {
    sweep: Sweep,
    out: PathBuf,
    jobs: usize,
    shard: (usize, usize),
}

fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let Some((a, b)) = s.split_once('/') else {
        bail!("--shard {s}: expected I/N, e.g. 0/4");
    };
    let (i, n): (usize, usize) = match (a.trim().parse(), b.trim().parse()) {
        (Ok(i), Ok(n)) => (i, n),
        _ => bail!("--shard {s}: expected I/N with whole numbers, e.g. 0/4"),
    };
    if n == 0 || i >= n {
        bail!("--shard {s}: need N >= 1 and 0 <= I < N");
    }
    Ok((i, n))
}

impl BatchArgs {
    pub fn resolve(self) -> Result<BatchCommand> {
        let shard = match &self.shard {
            Some(s) => parse_shard(s)?,
            None => (0, 1),
        };
        let jobs = match self.jobs {
            Some(0) => bail!("--jobs 0: expected at least 1"),
            Some(j) => j,
            None => std::thread::available_parallelism().map_or(1, |n| n.get()),
        };
        Ok(BatchCommand {
            sweep: load_sweep(&self.file)?,
            out: self.out,
            jobs,
            shard,
        })
    }
}

pub fn run(cmd: BatchCommand) -> Result<()> {
    let BatchCommand {
        sweep,
        out,
        jobs,
        shard,
    } = cmd;
    let started = std::time::Instant::now();
    let rows = run_sweep(&sweep, jobs, shard);
    std::fs::create_dir_all(&out)?;
    let path = out.join("results.csv");
    rheograsp::output::atomic::write_file_atomic(
        &path,
        results_csv(&sweep, &rows, true).as_bytes(),
    )?;
    let failed = rows.iter().filter(|r| r.result.is_err()).count();
    println!(
        "batch '{}': {} of {} runs (shard {}/{}) on {} threads in {:.2} s, {} failed",
        sweep.file,
        rows.len(),
        sweep.len(),
        shard.0,
        shard.1,
        jobs,
        started.elapsed().as_secs_f64(),
        failed
    );
    super::print_written(&[path]);
    if failed > 0 {
        bail!("{failed} run(s) failed (see the error column of results.csv)");
    }
    Ok(())
}
