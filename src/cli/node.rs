//! `rheograsp node [--config FILE] [--namespace NS] [--no-shm]
//! [--require-loopback-only] [--run-for S]`: the ROS 2 node.

use anyhow::{bail, Context, Result};
use clap::Args;
use rheograsp::node::{build_simulation, run_node, NodeConfig, RosEnvironment, RunOptions};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Arguments of `rheograsp node`.
#[derive(Args, Debug, Clone)]
pub struct NodeArgs {
    /// Node configuration (default: the built-in defaults, which are those
    /// of config/node.toml).
    #[arg(long)]
    config: Option<PathBuf>,
    /// ROS namespace, overriding `ros.namespace` of the config (e.g. /left).
    #[arg(long)]
    namespace: Option<String>,
    /// Do not open the iceoryx2 shared-memory services (`[shm]` of the config).
    #[arg(long)]
    no_shm: bool,
    /// Refuse to start unless `lo` is the only network interface (inside
    /// `unshare --net`); the launch scripts for machines without a network
    /// pass it.
    #[arg(long)]
    require_loopback_only: bool,
    /// Stop after this many seconds of wall time (default: until SIGINT or
    /// SIGTERM).
    #[arg(long)]
    run_for: Option<f64>,
}

/// Resolve the configuration, check the environment and run the node.
pub fn run(args: NodeArgs) -> Result<()> {
    let (mut cfg, file) = match &args.config {
        Some(p) => (NodeConfig::load(p)?, p.clone()),
        // the defaults are config/node.toml's values; its folder resolves
        // the scene's relative paths
        None => (
            NodeConfig::default(),
            super::shipped_path("config/node.toml"),
        ),
    };
    if let Some(ns) = &args.namespace {
        cfg.ros.namespace = ns.clone();
        cfg.validate(Path::new("--namespace"))?;
    }
    if args.no_shm {
        cfg.shm.enabled = false;
    }
    let env = RosEnvironment::from_process()?;
    if args.require_loopback_only {
        rheograsp::node::netns::loopback_only()?;
    }
    let run_for = match args.run_for {
        None => None,
        Some(s) if s.is_finite() && s > 0.0 => Some(Duration::from_secs_f64(s)),
        Some(s) => bail!("--run-for: expected seconds > 0, got {s}"),
    };
    init_logging();
    let sim = build_simulation(&cfg, &file).context("building the node's simulation")?;
    run_node(
        cfg,
        env,
        sim,
        RunOptions {
            run_for,
            ..Default::default()
        },
    )?;
    Ok(())
}

/// Log to stderr: `RHEOGRASP_LOG` = error|warn|info|debug|trace (default
/// info) for this crate, errors of the DDS libraries.
struct StderrLogger {
    level: log::LevelFilter,
}

impl log::Log for StderrLogger {
    fn enabled(&self, m: &log::Metadata) -> bool {
        if m.target().starts_with("rheograsp") {
            m.level() <= self.level
        } else {
            m.level() <= log::LevelFilter::Error.min(self.level)
        }
    }
    fn log(&self, r: &log::Record) {
        // rustdds reports every endpoint it drops after its event loop
        // stopped as an error; that is shutdown, not a fault
        if self.enabled(r.metadata()) && !r.args().to_string().starts_with("Cannot remove") {
            eprintln!("[{} {}] {}", r.level(), r.target(), r.args());
        }
    }
    fn flush(&self) {}
}

fn init_logging() {
    let level = std::env::var("RHEOGRASP_LOG")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(log::LevelFilter::Info);
    let logger = Box::leak(Box::new(StderrLogger { level }));
    if log::set_logger(logger).is_ok() {
        log::set_max_level(level);
    }
}
