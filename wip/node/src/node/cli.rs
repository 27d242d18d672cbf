//! `rheograsp node`: arguments and the run, called from `main`.

use super::config::NodeConfig;
use super::env::RosEnvironment;
use super::ros::{run_node, RunOptions};
use super::scene::build_simulation;
use std::path::PathBuf;
use std::time::Duration;

/// Arguments of `rheograsp node`.
#[derive(clap::Args, Debug, Clone)]
pub struct NodeArgs {
    /// Node configuration (default: the built-in defaults, which are those
    /// of config/node.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// ROS namespace, overriding `ros.namespace` of the config (e.g. /left).
    #[arg(long)]
    pub namespace: Option<String>,
    /// Refuse to start unless `lo` is the only network interface (inside
    /// `unshare --net`); the launch scripts for machines without a network
    /// pass it.
    #[arg(long)]
    pub require_loopback_only: bool,
    /// Stop after this many seconds of wall time (default: until SIGINT or
    /// SIGTERM).
    #[arg(long)]
    pub run_for: Option<f64>,
}

/// Errors of `rheograsp node` before or while running.
#[derive(Debug, thiserror::Error)]
pub enum NodeCliError {
    /// Bad config file or value.
    #[error(transparent)]
    Config(#[from] super::config::NodeConfigError),
    /// Bad ROS environment variable.
    #[error(transparent)]
    Env(#[from] super::env::RosEnvError),
    /// Not in a loopback-only network namespace although required.
    #[error(transparent)]
    Netns(#[from] super::netns::NetnsError),
    /// The simulation could not be built.
    #[error(transparent)]
    Scene(#[from] super::scene::SceneBuildError),
    /// The node failed.
    #[error(transparent)]
    Node(#[from] super::ros::NodeError),
    /// `--run-for` not a positive number.
    #[error("--run-for: expected seconds > 0, got {0}")]
    RunFor(f64),
}

/// Resolve the configuration, check the environment and run the node.
pub fn run(args: NodeArgs) -> Result<(), NodeCliError> {
    let (mut cfg, dir) = match &args.config {
        Some(p) => (
            NodeConfig::load(p)?,
            p.parent().map(PathBuf::from).unwrap_or_default(),
        ),
        None => (NodeConfig::default(), PathBuf::from("config")),
    };
    if let Some(ns) = &args.namespace {
        cfg.ros.namespace = ns.clone();
        cfg.validate(std::path::Path::new("--namespace"))?;
    }
    let env = RosEnvironment::from_process()?;
    if args.require_loopback_only {
        super::netns::loopback_only()?;
    }
    let run_for = match args.run_for {
        None => None,
        Some(s) if s.is_finite() && s > 0.0 => Some(Duration::from_secs_f64(s)),
        Some(s) => return Err(NodeCliError::RunFor(s)),
    };
    let sim = build_simulation(&cfg, &dir)?;
    init_logging();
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
/// info) for this crate, warnings and errors of the DDS libraries.
struct StderrLogger {
    level: log::LevelFilter,
}

impl log::Log for StderrLogger {
    fn enabled(&self, m: &log::Metadata) -> bool {
        if m.target().starts_with("rheograsp") {
            m.level() <= self.level
        } else {
            m.level() <= log::Level::Warn.min(self.level.to_level().unwrap_or(log::Level::Warn))
        }
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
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
