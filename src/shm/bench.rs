//! `rheograsp shm-bench`: command → state latency over iceoryx2.
//!
//! A thread stands in for the physics step: at `rate` Hz it takes the newest
//! command from `<prefix>/command`, and publishes a full state sample (all
//! `nodes` node positions written) carrying that command's `seq` in
//! `command_seq`, then notifies the event. The client (the calling thread,
//! with its own iceoryx2 node) sends a command at a random phase of the
//! physics period, waits on the event, and stops the clock at the first state
//! sample whose `command_seq` is that command's. The latency therefore
//! includes the wait for the next physics step (uniform in 0..1/rate).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use rand::Rng;

use super::client::{CommandPublisher, StateSubscriber};
use super::command::CommandSubscriber;
use super::config::{ShmConfig, ShmError};
use super::layout::{CommandSample, MAX_NODES};
use super::state::StatePublisher;

/// Options of the latency benchmark.
#[derive(Debug, Clone, clap::Args)]
pub struct ShmBenchArgs {
    /// Rate of the stand-in physics loop (Hz).
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Commands to time.
    #[arg(long, default_value_t = 2000)]
    pub commands: usize,
    /// Object nodes written into every state sample (≤ 16384).
    #[arg(long, default_value_t = MAX_NODES)]
    pub nodes: usize,
    /// Service-name prefix (the bench must not share a running node's services).
    #[arg(long, default_value = "rheograsp_bench")]
    pub prefix: String,
}

/// Median, 99th percentile and maximum of a set of durations (µs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Percentiles {
    /// Median (µs).
    pub median_us: f64,
    /// 99th percentile (µs).
    pub p99_us: f64,
    /// Maximum (µs).
    pub max_us: f64,
}

impl Percentiles {
    /// Nearest-rank percentiles of `v` (µs); `None` if `v` is empty.
    pub fn of(v: &mut [f64]) -> Option<Self> {
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let rank = |q: f64| v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Some(Self {
            median_us: rank(0.5),
            p99_us: rank(0.99),
            max_us: v[v.len() - 1],
        })
    }
}

/// What the benchmark measured.
#[derive(Debug, Clone)]
pub struct ShmBenchReport {
    /// Command → first state sample carrying its `seq`.
    pub latency: Percentiles,
    /// Commands timed.
    pub commands: usize,
    /// Commands whose state sample did not arrive within 1 s.
    pub lost: usize,
    /// Physics steps run.
    pub steps: u64,
    /// Achieved physics rate (Hz).
    pub achieved_rate_hz: f64,
    /// Cost of one `StatePublisher::publish` (loan, zero, fill, send, notify).
    pub publish: Percentiles,
    /// Steps that started more than one period late.
    pub late_steps: u64,
}

struct PhysicsStats {
    steps: u64,
    wall: Duration,
    publish_us: Vec<f64>,
    late_steps: u64,
}

fn physics_loop(
    config: ShmConfig,
    rate: f64,
    nodes: usize,
    stop: Arc<AtomicBool>,
    ready: std::sync::mpsc::Sender<Result<(), String>>,
) -> Result<PhysicsStats, ShmError> {
    let setup = (|| -> Result<_, ShmError> {
        Ok((
            StatePublisher::new(&config)?,
            CommandSubscriber::new(&config, 2)?,
        ))
    })();
    let (mut state, mut commands) = match setup {
        Ok(p) => {
            let _ = ready.send(Ok(()));
            p
        }
        Err(e) => {
            let _ = ready.send(Err(e.to_string()));
            return Err(e);
        }
    };
    let period = Duration::from_secs_f64(1.0 / rate);
    let start = Instant::now();
    let mut q = [0.0f64; 2];
    let mut command_seq = 0u64;
    let mut publish_us = Vec::new();
    let mut late_steps = 0;
    let mut step: u64 = 0;
    while !stop.load(Ordering::Relaxed) {
        step += 1;
        let deadline = start + period.mul_f64(step as f64);
        let now = Instant::now();
        if now < deadline {
            std::thread::sleep(deadline - now);
        } else if now - deadline > period {
            late_steps += 1;
        }
        if let Some(c) = commands.try_recv_latest() {
            command_seq = c.seq;
            q = [c.joint_target[0], c.joint_target[1]];
        }
        let t = step as f64 / rate;
        let t0 = Instant::now();
        state.publish(|s| {
            s.stamp_ns = (t * 1e9) as u64;
            s.seq = step;
            s.command_seq = command_seq;
            s.n_joints = 2;
            s.n_links = 2;
            s.n_nodes = nodes as u32;
            s.joint_position[..2].copy_from_slice(&q);
            for (i, p) in s.node_position[..nodes].iter_mut().enumerate() {
                let x = (i % 128) as f32 * 1e-3;
                let z = (i / 128) as f32 * 1e-3;
                *p = [x, 0.0, z + 1e-6 * (step % 1000) as f32];
            }
        })?;
        publish_us.push(t0.elapsed().as_secs_f64() * 1e6);
    }
    Ok(PhysicsStats {
        steps: step,
        wall: start.elapsed(),
        publish_us,
        late_steps,
    })
}

/// Runs the benchmark.
pub fn run(args: &ShmBenchArgs) -> Result<ShmBenchReport, ShmError> {
    let bad = |field, expected: String| Err(ShmError::Config { field, expected });
    if !(args.rate.is_finite() && (1.0..=100_000.0).contains(&args.rate)) {
        return bad("--rate", format!("in 1..=100000 Hz, got {}", args.rate));
    }
    if args.nodes > MAX_NODES {
        return bad(
            "--nodes",
            format!("at most {MAX_NODES}, got {}", args.nodes),
        );
    }
    if args.commands == 0 {
        return bad("--commands", "at least 1".into());
    }
    let config = ShmConfig {
        prefix: args.prefix.clone(),
        node_name: "rheograsp_bench_physics".into(),
        ..ShmConfig::default()
    };
    config.validate()?;
    let stop = Arc::new(AtomicBool::new(false));
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let physics = {
        let (config, stop) = (config.clone(), stop.clone());
        let (rate, nodes) = (args.rate, args.nodes);
        std::thread::spawn(move || physics_loop(config, rate, nodes, stop, ready_tx))
    };
    let client = (|| -> Result<Vec<f64>, ShmError> {
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(ShmError::InvalidState(format!("physics side: {e}"))),
            Err(_) => return Err(ShmError::InvalidState("physics thread ended".into())),
        }
        let timeout = Duration::from_secs(5);
        let states = StateSubscriber::open(&config, "rheograsp_bench_client", 16, timeout)?;
        let commander = CommandPublisher::open(&config, "rheograsp_bench_commander", timeout)?;
        // wait for the first sample: both sides connected
        let t_connect = Instant::now();
        while states.try_recv()?.is_none() {
            if t_connect.elapsed() > timeout {
                return Err(ShmError::InvalidState("no state sample within 5 s".into()));
            }
            states.wait_event(Duration::from_millis(10))?;
        }
        let mut rng = rand::rng();
        let period_us = 1e6 / args.rate;
        let mut latencies = Vec::with_capacity(args.commands);
        for seq in 1..=args.commands as u64 {
            // a random phase of the physics period, plus one to three periods
            let pause = period_us * rng.random_range(1.0..4.0);
            std::thread::sleep(Duration::from_secs_f64(pause * 1e-6));
            while states.try_recv()?.is_some() {}
            let target = seq as f64 * 1e-4;
            let command = CommandSample::position(seq, 0, &[target, -target]);
            let t0 = Instant::now();
            commander.send(&command)?;
            'wait: loop {
                if t0.elapsed() > Duration::from_secs(1) {
                    break 'wait;
                }
                states.wait_event(Duration::from_millis(100))?;
                while let Some(s) = states.try_recv()? {
                    if s.command_seq >= seq {
                        let dt = t0.elapsed();
                        if s.command_seq != seq || s.joint_position[0] != target {
                            return Err(ShmError::InvalidState(format!(
                                "state for command {seq} carries command_seq {} and q0 {}",
                                s.command_seq, s.joint_position[0]
                            )));
                        }
                        latencies.push(dt.as_secs_f64() * 1e6);
                        break 'wait;
                    }
                }
            }
        }
        Ok(latencies)
    })();
    stop.store(true, Ordering::Relaxed);
    let stats = physics
        .join()
        .map_err(|_| ShmError::InvalidState("physics thread panicked".into()))??;
    let mut latencies = client?;
    let lost = args.commands - latencies.len();
    let latency = Percentiles::of(&mut latencies)
        .ok_or_else(|| ShmError::InvalidState("no command was answered".into()))?;
    let mut publish_us = stats.publish_us;
    Ok(ShmBenchReport {
        latency,
        commands: args.commands,
        lost,
        steps: stats.steps,
        achieved_rate_hz: stats.steps as f64 / stats.wall.as_secs_f64(),
        publish: Percentiles::of(&mut publish_us).unwrap_or(Percentiles {
            median_us: 0.0,
            p99_us: 0.0,
            max_us: 0.0,
        }),
        late_steps: stats.late_steps,
    })
}

/// `rheograsp shm-bench`: runs [`run`] and prints the figures.
pub fn run_cli(args: &ShmBenchArgs) -> Result<(), ShmError> {
    println!(
        "iceoryx2 command -> state latency: physics stand-in at {} Hz, {} nodes per sample ({} B), {} commands",
        args.rate,
        args.nodes,
        core::mem::size_of::<super::layout::StateSample>(),
        args.commands
    );
    let r = run(args)?;
    println!(
        "  latency   median {:8.1} us   p99 {:8.1} us   max {:8.1} us   ({} answered, {} lost)",
        r.latency.median_us,
        r.latency.p99_us,
        r.latency.max_us,
        r.commands - r.lost,
        r.lost
    );
    println!(
        "  publish   median {:8.1} us   p99 {:8.1} us   max {:8.1} us   (loan + zero + fill + send + notify)",
        r.publish.median_us, r.publish.p99_us, r.publish.max_us
    );
    println!(
        "  physics   {} steps at {:.1} Hz achieved, {} started more than one period late",
        r.steps, r.achieved_rate_hz, r.late_steps
    );
    Ok(())
}
