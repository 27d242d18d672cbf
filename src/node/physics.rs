//! The physics thread: owns the [`NodeSimulation`], steps it, and talks to
//! the DDS side only through bounded channels.
//!
//! - Inputs (commands, trajectories, reset) arrive on a bounded
//!   `std::sync::mpsc::sync_channel`; the DDS side only ever `try_send`s
//!   (a full queue drops the command and counts it), and the physics drains
//!   the whole queue before every step, so the last command per joint wins.
//! - Snapshots leave every `physics_rate / publish_rate` steps on a bounded
//!   tokio channel. In real time a full channel drops the snapshot (counted):
//!   the physics never waits for the network. In lockstep the physics waits,
//!   so every simulated publish instant reaches the topics.
//! - Statistics are atomics read by `/diagnostics`.

use super::config::{ClockMode, NodeConfig};
use super::sim::{JointCommand, JointTarget, NodeSimulation, Rejected, Snapshot};
use super::trajectory::Trajectory;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// How far behind the wall clock the real-time loop may fall and still catch
/// up by stepping without sleeping; beyond it re-anchors (the lost time is
/// counted in `overruns`, not replayed).
pub const MAX_CATCH_UP: Duration = Duration::from_millis(50);

/// Something the DDS side asks of the physics.
#[derive(Debug)]
pub enum PhysicsInput {
    /// Position targets; `seq` is reported back as `command_seq`.
    Command {
        /// Node-assigned, increasing.
        seq: u64,
        /// Validated command.
        cmd: JointCommand,
    },
    /// A trajectory to follow; replaces any active one.
    Trajectory {
        /// Node-assigned, increasing; reported as `trajectory_seq` while
        /// it is active.
        seq: u64,
        /// Validated trajectory.
        trajectory: Trajectory,
        /// Start in the node's clock (ns; wall time in real time, sim time
        /// in lockstep); `None` = now.
        start_ns: Option<i64>,
    },
    /// Back to the initial state; the reply is sent when done.
    Reset {
        /// Gets `()` after the reset.
        reply: tokio::sync::oneshot::Sender<()>,
    },
}

/// One snapshot as it leaves the physics thread.
#[derive(Clone, Debug)]
pub struct Published {
    /// The state.
    pub snapshot: Arc<Snapshot>,
    /// Header stamp (ns since the epoch in real time; sim time in
    /// lockstep).
    pub stamp_ns: i64,
    /// Seq of the last command (or trajectory) applied before this step.
    pub command_seq: u64,
    /// Seq of the active trajectory, 0 when none.
    pub trajectory_seq: u64,
    /// Seq of a trajectory that finished (time past its last point) at or
    /// before this snapshot and was not replaced, 0 otherwise.
    pub trajectory_done_seq: u64,
    /// Whether the mesh topics are due with this snapshot.
    pub mesh_due: bool,
    /// Wall instant the step finished (latency measurements).
    pub finished_at: Instant,
}

/// What the physics thread sends.
#[derive(Debug)]
pub enum PhysicsOutput {
    /// A snapshot to publish.
    Snapshot(Published),
    /// The simulation failed; the thread has stopped.
    Failed(String),
}

/// Counters shared with `/diagnostics` (all monotone except the window
/// values, which the reader swaps to zero).
#[derive(Debug, Default)]
pub struct PhysicsStats {
    /// Steps since start.
    pub steps: AtomicU64,
    /// Sum of step compute times in the current window (ns).
    pub window_step_ns: AtomicU64,
    /// Largest step compute time in the current window (ns).
    pub window_step_max_ns: AtomicU64,
    /// Steps in the current window.
    pub window_steps: AtomicU64,
    /// Real-time steps that started late by more than one step.
    pub overruns: AtomicU64,
    /// Snapshots dropped because the publish queue was full.
    pub snapshots_dropped: AtomicU64,
    /// Commands applied.
    pub commands_applied: AtomicU64,
    /// Commands the simulation refused.
    pub commands_rejected: AtomicU64,
    /// Resets done.
    pub resets: AtomicU64,
    /// Commands rejected by the step hooks (out-of-band channels such as
    /// iceoryx2), by `/diagnostics` key.
    pub hook_rejections: HookRejections,
}

/// Rejection counters of the [`StepHook`]s, by `/diagnostics` key (e.g.
/// "iceoryx2 rejected mode"). A hook declares its keys when it is built
/// (so they show as 0) and sets the counts when they change; `/diagnostics`
/// lists them and adds them to "rejected total".
#[derive(Debug, Default)]
pub struct HookRejections(std::sync::Mutex<Vec<(&'static str, u64)>>);

impl HookRejections {
    /// Set the count of `key` (added if new).
    pub fn set(&self, key: &'static str, count: u64) {
        let mut v = self.0.lock().unwrap_or_else(|e| e.into_inner());
        match v.iter_mut().find(|(k, _)| *k == key) {
            Some(e) => e.1 = count,
            None => v.push((key, count)),
        }
    }

    /// Every (key, count), in the order the keys were first set.
    pub fn counts(&self) -> Vec<(&'static str, u64)> {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

/// Hooks called on the physics thread around every step (e.g. the
/// iceoryx2 state publisher and command subscriber): they see every step,
/// not only the published ones, and must not block. They are built on the
/// physics thread by a [`HookFactory`] (iceoryx2 ports are not `Send`).
pub trait StepHook {
    /// Before a step: push commands received out of band as (the sender's
    /// seq, command); each is applied to the simulation right after.
    fn before_step(&mut self, _commands: &mut Vec<(u64, JointCommand)>) {}
    /// The outcome of applying the command with this seq.
    fn applied(&mut self, _seq: u64, _result: Result<(), &Rejected>) {}
    /// After a step, with its snapshot and header stamp.
    fn after_step(&mut self, _snapshot: &Snapshot, _stamp_ns: i64) {}
}

/// What a [`HookFactory`] knows of the simulation.
#[derive(Clone, Debug)]
pub struct HookContext {
    /// Joint names, order of `/joint_states`.
    pub joint_names: Vec<String>,
    /// Per joint: can be commanded (mimic joints cannot).
    pub actuated: Vec<bool>,
    /// Contact link names.
    pub contact_links: Vec<String>,
    /// The physics counters (a hook reports its rejections in
    /// [`PhysicsStats::hook_rejections`]).
    pub stats: Arc<PhysicsStats>,
}

/// Builds a [`StepHook`] on the physics thread; an error stops the node
/// before the first step.
pub type HookFactory = Box<dyn FnOnce(&HookContext) -> Result<Box<dyn StepHook>, String> + Send>;

/// Handle to the running physics thread.
pub struct PhysicsHandle {
    /// Inputs (bounded; use `try_send`).
    pub input: SyncSender<PhysicsInput>,
    /// Shared counters.
    pub stats: Arc<PhysicsStats>,
    /// Set to stop the thread.
    pub stop: Arc<AtomicBool>,
    /// The thread.
    pub thread: std::thread::JoinHandle<()>,
}

fn wall_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as i64)
        .unwrap_or(0)
}

/// The node steps by a fixed `h` from time 0 (start and reset), so its
/// simulation time is k·h. A simulation that sums `t += h` drifts from that
/// by up to about k·ε·t: 0.5 ns after 180 957 steps of 1 ms (seen in CI),
/// enough for a lockstep stamp `round(t·1e9)` to miss the step grid by
/// 1 ns. Snapping `t` to the nearest k·h removes the drift (it is far below
/// h/2), so every lockstep stamp and iceoryx2 `stamp_ns` is the step time
/// rounded to the nanosecond.
pub fn on_step_grid(t: f64, h: f64) -> f64 {
    (t / h).round() * h
}

struct ActiveTrajectory {
    seq: u64,
    trajectory: Trajectory,
    start_ns: i64,
    q0: Vec<f64>,
    buf: Vec<f64>,
}

/// Spawn the physics thread with `sim`; snapshots go to `out`.
pub fn spawn_physics(
    mut sim: Box<dyn NodeSimulation>,
    cfg: &NodeConfig,
    out: tokio::sync::mpsc::Sender<PhysicsOutput>,
    factories: Vec<HookFactory>,
) -> std::io::Result<PhysicsHandle> {
    let (tx, rx) = std::sync::mpsc::sync_channel(cfg.channels.command_capacity);
    let stats = Arc::new(PhysicsStats::default());
    let stop = Arc::new(AtomicBool::new(false));
    let h = cfg.step();
    let mode = cfg.clock.mode;
    let publish_every = ((cfg.clock.physics_rate / cfg.clock.publish_rate).round() as u64).max(1);
    let mesh_every = ((cfg.clock.physics_rate / cfg.clock.mesh_rate).round() as u64).max(1);
    let (stats2, stop2) = (stats.clone(), stop.clone());
    let thread = std::thread::Builder::new()
        .name("rheograsp-physics".into())
        .spawn(move || {
            let ctx = HookContext {
                joint_names: sim.joint_names().to_vec(),
                actuated: (0..sim.joint_names().len())
                    .map(|j| sim.is_actuated(j))
                    .collect(),
                contact_links: sim.contact_links().to_vec(),
                stats: stats2.clone(),
            };
            let mut hooks = Vec::with_capacity(factories.len());
            for f in factories {
                match f(&ctx) {
                    Ok(h) => hooks.push(h),
                    Err(e) => {
                        log::error!("{e}");
                        let _ = out.blocking_send(PhysicsOutput::Failed(e));
                        return;
                    }
                }
            }
            let mut lp = Loop {
                sim: sim.as_mut(),
                rx,
                out,
                stats: stats2,
                stop: stop2,
                h,
                mode,
                publish_every,
                mesh_every,
                command_seq: 0,
                trajectory: None,
                trajectory_done_seq: 0,
                hook_cmds: Vec::new(),
                positions: Vec::new(),
            };
            lp.run(&mut hooks);
        })?;
    Ok(PhysicsHandle {
        input: tx,
        stats,
        stop,
        thread,
    })
}

struct Loop<'a> {
    sim: &'a mut dyn NodeSimulation,
    rx: Receiver<PhysicsInput>,
    out: tokio::sync::mpsc::Sender<PhysicsOutput>,
    stats: Arc<PhysicsStats>,
    stop: Arc<AtomicBool>,
    h: f64,
    mode: ClockMode,
    publish_every: u64,
    mesh_every: u64,
    command_seq: u64,
    trajectory: Option<ActiveTrajectory>,
    trajectory_done_seq: u64,
    hook_cmds: Vec<(u64, JointCommand)>,
    positions: Vec<f64>,
}

impl Loop<'_> {
    fn clock_ns(&self, sim_time: f64) -> i64 {
        match self.mode {
            ClockMode::Realtime => wall_ns(),
            ClockMode::Lockstep => (sim_time * 1e9).round() as i64,
        }
    }

    fn apply(&mut self, seq: u64, cmd: &JointCommand) {
        match self.sim.apply(cmd) {
            Ok(()) => {
                self.command_seq = self.command_seq.max(seq);
                self.stats.commands_applied.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => {
                self.stats.commands_rejected.fetch_add(1, Ordering::Relaxed);
                log::warn!("command {seq} rejected by the simulation: {e}");
            }
        }
    }

    /// Drain the input queue. Returns false when the DDS side is gone.
    fn drain(&mut self, sim_time: f64) -> bool {
        loop {
            match self.rx.try_recv() {
                Ok(PhysicsInput::Command { seq, cmd }) => {
                    // a direct command replaces a running trajectory
                    self.trajectory = None;
                    self.apply(seq, &cmd);
                }
                Ok(PhysicsInput::Trajectory {
                    seq,
                    trajectory,
                    start_ns,
                }) => {
                    let q0 = trajectory
                        .joints
                        .iter()
                        .map(|&j| self.positions.get(j).copied().unwrap_or(0.0))
                        .collect();
                    let n = trajectory.joints.len();
                    self.trajectory = Some(ActiveTrajectory {
                        seq,
                        trajectory,
                        start_ns: start_ns.unwrap_or_else(|| self.clock_ns(sim_time)),
                        q0,
                        buf: vec![0.0; n],
                    });
                    self.command_seq = self.command_seq.max(seq);
                }
                Ok(PhysicsInput::Reset { reply }) => {
                    self.sim.reset();
                    self.trajectory = None;
                    self.stats.resets.fetch_add(1, Ordering::Relaxed);
                    let snap = self.sim.snapshot();
                    self.positions.clone_from(&snap.joint_position);
                    let _ = reply.send(());
                    let stamp = self.clock_ns(snap.time);
                    self.send(snap, stamp, true);
                }
                Err(TryRecvError::Empty) => return true,
                Err(TryRecvError::Disconnected) => return false,
            }
        }
    }

    fn follow_trajectory(&mut self, sim_time: f64) {
        let now = self.clock_ns(sim_time);
        let Some(active) = self.trajectory.as_mut() else {
            return;
        };
        if now < active.start_ns {
            return; // not started yet: hold
        }
        let t = (now - active.start_ns) as f64 * 1e-9;
        active.trajectory.sample(&active.q0, t, &mut active.buf);
        let cmd = JointCommand {
            targets: active
                .trajectory
                .joints
                .iter()
                .zip(&active.buf)
                .map(|(&joint, &position)| JointTarget {
                    joint,
                    position,
                    max_effort: None,
                })
                .collect(),
        };
        let (seq, done) = (active.seq, t >= active.trajectory.duration());
        if let Err(e) = self.sim.apply(&cmd) {
            log::warn!("trajectory {seq} rejected by the simulation: {e}; stopped");
            self.stats.commands_rejected.fetch_add(1, Ordering::Relaxed);
            self.trajectory = None;
            return;
        }
        if done {
            self.trajectory = None;
            self.trajectory_done_seq = seq;
        }
    }

    /// Returns false when the receiver is gone.
    fn send(&mut self, snap: Snapshot, stamp_ns: i64, mesh_due: bool) -> bool {
        let published = Published {
            snapshot: Arc::new(snap),
            stamp_ns,
            command_seq: self.command_seq,
            trajectory_seq: self.trajectory.as_ref().map_or(0, |t| t.seq),
            trajectory_done_seq: self.trajectory_done_seq,
            mesh_due,
            finished_at: Instant::now(),
        };
        match self.mode {
            ClockMode::Realtime => match self.out.try_send(PhysicsOutput::Snapshot(published)) {
                Ok(()) => true,
                Err(tokio::sync::mpsc::error::TrySendError::Full(_)) => {
                    self.stats.snapshots_dropped.fetch_add(1, Ordering::Relaxed);
                    true
                }
                Err(tokio::sync::mpsc::error::TrySendError::Closed(_)) => false,
            },
            ClockMode::Lockstep => self
                .out
                .blocking_send(PhysicsOutput::Snapshot(published))
                .is_ok(),
        }
    }

    fn run(&mut self, hooks: &mut [Box<dyn StepHook>]) {
        let mut first = self.sim.snapshot();
        first.time = on_step_grid(first.time, self.h);
        self.positions.clone_from(&first.joint_position);
        let mut sim_time = first.time;
        let stamp = self.clock_ns(sim_time);
        if !self.send(first, stamp, true) {
            return;
        }
        let step_dur = Duration::from_secs_f64(self.h);
        let mut next = Instant::now() + step_dur;
        let mut k: u64 = 0;
        while !self.stop.load(Ordering::Relaxed) {
            if !self.drain(sim_time) {
                return;
            }
            for hook in hooks.iter_mut() {
                hook.before_step(&mut self.hook_cmds);
                for (seq, cmd) in self.hook_cmds.drain(..) {
                    // an out-of-band command replaces a running trajectory;
                    // its seq is the sender's, not the node's command_seq
                    self.trajectory = None;
                    let r = self.sim.apply(&cmd);
                    match &r {
                        Ok(()) => self.stats.commands_applied.fetch_add(1, Ordering::Relaxed),
                        Err(e) => {
                            log::warn!("out-of-band command {seq} rejected by the simulation: {e}");
                            self.stats.commands_rejected.fetch_add(1, Ordering::Relaxed)
                        }
                    };
                    hook.applied(seq, r.as_ref().map(|_| ()));
                }
            }
            self.follow_trajectory(sim_time);

            let t0 = Instant::now();
            let mut snap = match self.sim.step(self.h) {
                Ok(s) => s,
                Err(e) => {
                    log::error!("{e}");
                    let _ = self.out.blocking_send(PhysicsOutput::Failed(e.to_string()));
                    return;
                }
            };
            let dt = t0.elapsed().as_nanos() as u64;
            self.stats.steps.fetch_add(1, Ordering::Relaxed);
            self.stats.window_steps.fetch_add(1, Ordering::Relaxed);
            self.stats.window_step_ns.fetch_add(dt, Ordering::Relaxed);
            self.stats
                .window_step_max_ns
                .fetch_max(dt, Ordering::Relaxed);
            snap.time = on_step_grid(snap.time, self.h);
            sim_time = snap.time;
            self.positions.clone_from(&snap.joint_position);
            let stamp = self.clock_ns(sim_time);
            for hook in hooks.iter_mut() {
                hook.after_step(&snap, stamp);
            }
            k += 1;
            if k.is_multiple_of(self.publish_every) {
                let mesh_due = k.is_multiple_of(self.mesh_every);
                if !self.send(snap, stamp, mesh_due) {
                    return;
                }
                self.trajectory_done_seq = 0;
            }
            if self.mode == ClockMode::Realtime {
                let now = Instant::now();
                if now < next {
                    std::thread::sleep(next - now);
                } else if now - next > step_dur {
                    // late by more than a step (a slow step, or the OS
                    // woke us late): count it; catch up by stepping
                    // without sleeping, so simulated time keeps pace with
                    // the wall clock, unless so far behind that the burst
                    // would be long, then re-anchor
                    self.stats.overruns.fetch_add(1, Ordering::Relaxed);
                    if now - next > MAX_CATCH_UP {
                        next = now;
                    }
                }
                next += step_dur;
            }
        }
    }
}

/// `try_send` an input, mapping a full queue to `false`.
pub fn offer(input: &SyncSender<PhysicsInput>, msg: PhysicsInput) -> Result<(), QueueError> {
    match input.try_send(msg) {
        Ok(()) => Ok(()),
        Err(TrySendError::Full(_)) => Err(QueueError::Full),
        Err(TrySendError::Disconnected(_)) => Err(QueueError::Stopped),
    }
}

/// Why an input did not reach the physics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QueueError {
    /// The bounded queue is full.
    Full,
    /// The physics thread has stopped.
    Stopped,
}
