//! The `rheograsp` command line, shaped like ripgrep's: clap parses the raw
//! arguments into one `*Args` struct per subcommand, each resolves itself
//! into the library's own option types (checking what clap cannot), and
//! only then runs by calling public library functions. One file per
//! subcommand; every choice is a clap [`ValueEnum`](clap::ValueEnum).

mod batch;
mod bench;
mod estimate;
mod grasp;
mod materials;
mod node;
mod progress;
mod scene;
mod study;
mod synth;
mod trial;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};

/// Raw command-line arguments.
#[derive(Parser, Debug)]
#[command(
    name = "rheograsp",
    version,
    about = "Rheological food objects as FE models (Wang 2010)"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a push-hold-release trial described by a TOML file.
    Trial(trial::TrialArgs),
    /// List the material presets.
    Materials,
    /// Load a URDF hand and print it posed at the given joint values, as JSON.
    Hand(rheograsp::hand::cli::HandArgs),
    /// Fit material parameters to a compression experiment (thesis 5.2).
    Estimate(estimate::EstimateArgs),
    /// Write a synthetic experiment folder from a simulated trial.
    Synth(synth::SynthArgs),
    /// Run a scene with instruments and/or layers (config/scenes/*.toml).
    Scene(scene::SceneArgs),
    /// Run a strain-measure study (push-and-roll, displacement or force sweep; config/trials3d/).
    Study(study::StudyArgs),
    /// Serve the simulation as a ROS 2 node (topics, actions, iceoryx2: see the README).
    Node(node::NodeArgs),
    /// Run a scripted grasp trial: a URDF hand grasps an FE object (config/grasp/).
    Grasp(grasp::GraspArgs),
    /// Run a grasp trial over the cartesian product of parameter values.
    Batch(batch::BatchArgs),
    /// Print speed figures of the reference trials.
    Bench(bench::BenchArgs),
    /// Time the iceoryx2 command -> state latency (shared memory, 1 kHz stand-in loop).
    ShmBench(rheograsp::shm::bench::ShmBenchArgs),
}

/// Runs the parsed command.
/// True for the long-running subcommands that must survive a closed pipe
/// or socket (the node): the others may die of SIGPIPE like any Unix filter.
pub fn keeps_running_on_closed_pipe(cli: &Cli) -> bool {
    matches!(cli.command, Command::Node(_))
}

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Trial(a) => trial::run(a.resolve()?),
        Command::Materials => materials::run(),
        Command::Hand(a) => Ok(rheograsp::hand::cli::run_hand(&a)?),
        Command::Estimate(a) => estimate::run(a.resolve()?),
        Command::Synth(a) => synth::run(a.resolve()?),
        Command::Scene(a) => scene::run(a),
        Command::Study(a) => study::run(a),
        Command::Node(a) => node::run(a),
        Command::Grasp(a) => grasp::run(a.resolve()?),
        Command::Batch(a) => batch::run(a.resolve()?),
        Command::Bench(a) => bench::run(a.resolve()?),
        Command::ShmBench(a) => Ok(rheograsp::shm::bench::run_cli(&a)?),
    }
}

/// `rel` relative to the working folder when it exists there (running from
/// a checkout), else relative to the source tree this binary was built from.
pub(crate) fn shipped_path(rel: &str) -> PathBuf {
    let local = PathBuf::from(rel);
    if local.exists() {
        local
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
    }
}

/// Prints `wrote:` and one indented line per written file.
pub(crate) fn print_written(written: &[PathBuf]) {
    println!("wrote:");
    for p in written {
        println!("  {}", p.display());
    }
}
