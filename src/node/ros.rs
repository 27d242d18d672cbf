//! The DDS side: ros2-client on a tokio runtime. It owns no physics state:
//! it validates incoming messages, offers them to the physics thread, and
//! turns the snapshots that come back into topics.

use super::actions;
use super::config::{ClockMode, NodeConfig, ServiceMappingChoice};
use super::convert;
use super::env::RosEnvironment;
use super::physics::HookFactory;
use super::physics::{
    offer, spawn_physics, PhysicsHandle, PhysicsInput, PhysicsOutput, PhysicsStats, Published,
    QueueError,
};
use super::qos;
use super::sim::{FrameSpec, NodeSimulation};
use super::validate::{self, RejectKind, Rejection};
use crate::ros::msg::builtin_interfaces::Time;
use crate::ros::msg::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use crate::ros::msg::geometry_msgs::WrenchStamped;
use crate::ros::msg::rosgraph_msgs::Clock;
use crate::ros::msg::sensor_msgs::{JointState, PointCloud2};
use crate::ros::msg::std_msgs::String as RosString;
use crate::ros::msg::std_srvs::{TriggerRequest, TriggerResponse};
use crate::ros::msg::tf2_msgs::TFMessage;
use crate::ros::msg::trajectory_msgs::JointTrajectory;
use crate::ros::msg::visualization_msgs::Marker;
use crate::ros::{message_type_name, RosMessage};
use futures::StreamExt;
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::{Context, Name, NodeName, NodeOptions, ServiceMapping, ServiceTypeName};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use tokio::sync::watch;

/// Errors starting or running the node.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// DDS participant, topic, reader or writer could not be created.
    #[error("DDS setup failed for {what}: {message}")]
    Dds {
        /// What was being created.
        what: String,
        /// The middleware's message.
        message: String,
    },
    /// A bad name (namespace, topic).
    #[error("bad ROS name {name:?}: {message}")]
    Name {
        /// The name.
        name: String,
        /// Why.
        message: String,
    },
    /// The physics thread could not start or stopped with an error.
    #[error("physics: {0}")]
    Physics(String),
    /// The tokio runtime could not start.
    #[error("tokio runtime: {0}")]
    Runtime(std::io::Error),
}

fn dds<E: std::fmt::Debug>(what: impl Into<String>) -> impl FnOnce(E) -> NodeError {
    let what = what.into();
    move |e| NodeError::Dds {
        what,
        message: format!("{e:?}"),
    }
}

/// State shared by the node's tasks.
pub struct Shared {
    /// The configuration.
    pub cfg: NodeConfig,
    /// Joint names of the simulation (order of `/joint_states`).
    pub joint_names: Vec<String>,
    /// Inputs of the physics thread.
    pub input: std::sync::mpsc::SyncSender<PhysicsInput>,
    /// Counters of the physics thread.
    pub stats: Arc<PhysicsStats>,
    /// Last command seq handed out.
    seq: AtomicU64,
    /// Rejections by kind (index of [`RejectKind::ALL`]).
    rejected: [AtomicU64; RejectKind::ALL.len()],
    /// Commands accepted (offered to the physics).
    pub accepted: AtomicU64,
    /// Publications that failed (a writer's window full, etc.).
    pub publish_failures: AtomicU64,
    /// The latest snapshot (for the action servers).
    pub latest: watch::Receiver<Option<Published>>,
}

impl Shared {
    /// Next command sequence number (starts at 1).
    pub fn next_seq(&self) -> u64 {
        self.seq.fetch_add(1, Ordering::Relaxed) + 1
    }

    /// Count and log a rejection.
    pub fn reject(&self, topic: &str, r: &Rejection) {
        self.rejected[r.kind.index()].fetch_add(1, Ordering::Relaxed);
        log::warn!("{topic}: rejected: {}", r.message);
    }

    /// Rejections of one kind so far.
    pub fn rejected(&self, kind: RejectKind) -> u64 {
        self.rejected[kind.index()].load(Ordering::Relaxed)
    }

    /// Offer an input to the physics, counting a full queue.
    pub fn offer(&self, topic: &str, input: PhysicsInput) -> Result<(), QueueError> {
        let r = offer(&self.input, input);
        if r == Err(QueueError::Full) {
            self.reject(
                topic,
                &Rejection {
                    kind: RejectKind::QueueFull,
                    message: "command queue to the physics thread full".into(),
                },
            );
        }
        r
    }

    /// Resolve a name (relative names in the node namespace) to an
    /// absolute one; see [`resolve_name`].
    pub fn name(&self, name: &str) -> Result<Name, NodeError> {
        resolve_name(&self.cfg.ros.namespace, name)
    }
}

/// Options of [`run_node`].
#[derive(Default)]
pub struct RunOptions {
    /// Extra hooks run on the physics thread every step (the iceoryx2
    /// channel of `[shm]` is added by [`run_node`] itself when enabled).
    pub hooks: Vec<HookFactory>,
    /// Stop after this much wall time (tests, demos); `None` = until
    /// SIGINT/SIGTERM.
    pub run_for: Option<Duration>,
    /// Stop when this becomes true (polled every 50 ms).
    pub stop: Option<Arc<std::sync::atomic::AtomicBool>>,
}

/// Run the node until SIGINT/SIGTERM (or `opts.run_for`): builds a tokio
/// runtime, the DDS participant for `env`, the physics thread owning `sim`,
/// and every topic, service and action of the README's table.
pub fn run_node(
    cfg: NodeConfig,
    env: RosEnvironment,
    sim: Box<dyn NodeSimulation>,
    opts: RunOptions,
) -> Result<(), NodeError> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(NodeError::Runtime)?;
    rt.block_on(serve(cfg, env, sim, opts))
}

/// Resolve `name` as rcl does: absolute names stay, relative ones go under
/// `namespace`. The result is always absolute, because ros2-client 0.12
/// joins a relative name to the root namespace `/` as `rt//name`, a topic
/// no other ROS 2 implementation would match.
pub fn resolve_name(namespace: &str, name: &str) -> Result<Name, NodeError> {
    let full = if name.starts_with('/') {
        name.to_string()
    } else if namespace == "/" {
        format!("/{name}")
    } else {
        format!("{}/{name}", namespace.trim_end_matches('/'))
    };
    Name::parse(&full).map_err(|e| NodeError::Name {
        name: full.clone(),
        message: format!("{e:?}"),
    })
}

fn wall_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as i64)
        .unwrap_or(0)
}

struct Statics {
    joint_names: Vec<String>,
    contact_links: Vec<String>,
    frames: Vec<FrameSpec>,
    urdf: String,
}

async fn serve(
    cfg: NodeConfig,
    env: RosEnvironment,
    sim: Box<dyn NodeSimulation>,
    opts: RunOptions,
) -> Result<(), NodeError> {
    let statics = Statics {
        joint_names: sim.joint_names().to_vec(),
        contact_links: sim.contact_links().to_vec(),
        frames: sim.frames().to_vec(),
        urdf: sim.urdf().to_string(),
    };
    for j in &cfg.gripper.joints {
        match statics.joint_names.iter().position(|n| n == j) {
            None => {
                return Err(NodeError::Physics(format!(
                    "gripper.joints names {j:?}, which the simulation does not have (joints: {})",
                    statics.joint_names.join(", ")
                )))
            }
            Some(i) if !sim.is_actuated(i) => {
                return Err(NodeError::Physics(format!(
                    "gripper.joints names {j:?}, a mimic joint: name its leader"
                )))
            }
            Some(_) => {}
        }
    }

    // DDS participant with the ROS environment applied.
    let mut dpb = DomainParticipantBuilder::new(env.domain_id);
    if let Some(nets) = env.only_networks() {
        dpb = dpb.with_only_networks(nets);
    }
    dpb = dpb.same_host_loopback(env.same_host_loopback());
    let dp = dpb.build().map_err(dds("domain participant"))?;
    let context = Context::from_domain_participant(dp).map_err(dds("ROS context"))?;
    let node_name =
        NodeName::new(&cfg.ros.namespace, "rheograsp").map_err(|e| NodeError::Name {
            name: cfg.ros.namespace.clone(),
            message: format!("{e:?}"),
        })?;
    let mut node = context
        .new_node(node_name, NodeOptions::new().enable_rosout(true))
        .map_err(dds("node"))?;
    tokio::spawn(node.spinner().map_err(dds("spinner"))?.spin());
    log::info!(
        "rheograsp node {} on DDS domain {} ({:?} discovery), {:?} clock",
        node.fully_qualified_name(),
        env.domain_id,
        env.range,
        cfg.clock.mode
    );

    // Physics thread, with the iceoryx2 channel first.
    let mut hooks = Vec::new();
    if cfg.shm.enabled {
        hooks.push(super::shm::ShmHook::factory(cfg.shm.config.clone()));
    }
    hooks.extend(opts.hooks);
    let (out_tx, mut out_rx) = tokio::sync::mpsc::channel(cfg.channels.snapshot_capacity);
    let PhysicsHandle {
        input,
        stats,
        stop,
        thread,
    } = spawn_physics(sim, &cfg, out_tx, hooks)
        .map_err(|e| NodeError::Physics(format!("cannot start the physics thread: {e}")))?;
    let (latest_tx, latest_rx) = watch::channel::<Option<Published>>(None);
    let shared = Arc::new(Shared {
        cfg: cfg.clone(),
        joint_names: statics.joint_names.clone(),
        input,
        stats,
        seq: AtomicU64::new(0),
        rejected: Default::default(),
        accepted: AtomicU64::new(0),
        publish_failures: AtomicU64::new(0),
        latest: latest_rx,
    });

    let mapping = match cfg.ros.service_mapping {
        ServiceMappingChoice::Cyclone => ServiceMapping::Cyclone,
        ServiceMappingChoice::Enhanced => ServiceMapping::Enhanced,
    };

    // Publishers.
    let pubs = Publishers {
        joint_states: publisher::<JointState>(
            &mut node,
            &shared,
            "joint_states",
            qos::ros_default(),
        )?,
        tf: publisher::<TFMessage>(&mut node, &shared, "/tf", qos::tf())?,
        clock: (cfg.clock.mode == ClockMode::Lockstep)
            .then(|| publisher::<Clock>(&mut node, &shared, "/clock", qos::clock()))
            .transpose()?,
        contacts: statics
            .contact_links
            .iter()
            .map(|l| {
                publisher::<WrenchStamped>(
                    &mut node,
                    &shared,
                    &format!("rheograsp/contact/{l}"),
                    qos::ros_default(),
                )
            })
            .collect::<Result<_, NodeError>>()?,
        support: publisher::<WrenchStamped>(
            &mut node,
            &shared,
            "rheograsp/support_wrench",
            qos::ros_default(),
        )?,
        mesh: publisher::<Marker>(&mut node, &shared, "rheograsp/mesh", qos::ros_default())?,
        nodes: publisher::<PointCloud2>(&mut node, &shared, "rheograsp/nodes", qos::sensor_data())?,
    };
    let tf_static = publisher::<TFMessage>(&mut node, &shared, "/tf_static", qos::latched())?;
    let robot_description =
        publisher::<RosString>(&mut node, &shared, "robot_description", qos::latched())?;
    let diagnostics =
        publisher::<DiagnosticArray>(&mut node, &shared, "/diagnostics", qos::ros_default())?;

    // Latched topics, once.
    let stamp0 = match cfg.clock.mode {
        ClockMode::Realtime => wall_ns(),
        ClockMode::Lockstep => 0,
    };
    robot_description
        .publish(RosString {
            data: statics.urdf.clone(),
        })
        .map_err(dds("publishing /robot_description"))?;
    tf_static
        .publish(convert::tf_static(
            &statics.frames,
            &cfg.ros.frame_prefix,
            stamp0,
        ))
        .map_err(dds("publishing /tf_static"))?;

    // Subscriptions.
    let sub_cmd = subscription::<JointState>(&mut node, &shared, JOINT_COMMAND)?;
    let sub_traj = subscription::<JointTrajectory>(&mut node, &shared, JOINT_TRAJECTORY)?;

    // Reset service.
    let reset_server = node
        .create_server::<TriggerRequest, TriggerResponse>(
            mapping,
            &shared.name("rheograsp/reset")?,
            &ServiceTypeName::new("std_srvs", "Trigger"),
            qos::services(),
            qos::services(),
        )
        .map_err(dds("service rheograsp/reset"))?;

    // Action servers.
    let gripper = actions::create_gripper_server(&mut node, mapping, &shared)?;
    let fjt = actions::create_trajectory_server(&mut node, mapping, &shared)?;

    // Tasks.
    spawn_subscription_task(sub_cmd, shared.clone(), JOINT_COMMAND, handle_joint_command);
    spawn_subscription_task(
        sub_traj,
        shared.clone(),
        JOINT_TRAJECTORY,
        handle_joint_trajectory,
    );
    let s = shared.clone();
    tokio::spawn(async move {
        let mut requests = std::pin::pin!(reset_server.receive_request_stream());
        while let Some(r) = requests.next().await {
            let Ok((id, _req)) = r else {
                log::warn!("rheograsp/reset: undecodable request");
                continue;
            };
            let (tx, rx) = tokio::sync::oneshot::channel();
            let response = match offer(&s.input, PhysicsInput::Reset { reply: tx }) {
                Ok(()) => match tokio::time::timeout(Duration::from_secs(5), rx).await {
                    Ok(Ok(())) => TriggerResponse {
                        success: true,
                        message: "reset to the initial state".into(),
                    },
                    _ => TriggerResponse {
                        success: false,
                        message: "the physics thread did not answer within 5 s".into(),
                    },
                },
                Err(e) => TriggerResponse {
                    success: false,
                    message: format!("physics input queue: {e:?}"),
                },
            };
            if let Err(e) = reset_server.async_send_response(id, response).await {
                log::warn!("rheograsp/reset: cannot send the response: {e:?}");
            }
        }
    });
    tokio::spawn(actions::run_gripper_server(gripper, shared.clone()));
    tokio::spawn(actions::run_trajectory_server(fjt, shared.clone()));
    let s = shared.clone();
    let diag_period = Duration::from_secs_f64(1.0 / cfg.clock.diagnostics_rate);
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(diag_period);
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut last = (Instant::now(), s.stats.steps.load(Ordering::Relaxed));
        loop {
            tick.tick().await;
            let now = Instant::now();
            let steps = s.stats.steps.load(Ordering::Relaxed);
            let rate = (steps - last.1) as f64 / (now - last.0).as_secs_f64().max(1e-9);
            last = (now, steps);
            let msg = diagnostics_message(&s, rate);
            if diagnostics.publish(msg).is_err() {
                s.publish_failures.fetch_add(1, Ordering::Relaxed);
            }
        }
    });

    // Main loop: snapshots to topics.
    let world = cfg.ros.world_frame.clone();
    let prefix = cfg.ros.frame_prefix.clone();
    let contact_frames: Vec<String> = statics
        .contact_links
        .iter()
        .map(|l| format!("{prefix}{l}"))
        .collect();
    let deadline = opts.run_for.map(|d| tokio::time::Instant::now() + d);
    let external_stop = opts.stop.clone();
    let mut poll = tokio::time::interval(Duration::from_millis(50));
    let result = loop {
        let sleep_until = async {
            match deadline {
                Some(d) => tokio::time::sleep_until(d).await,
                None => std::future::pending().await,
            }
        };
        let out = tokio::select! {
            o = out_rx.recv() => o,
            _ = shutdown_signal() => break Ok(()),
            _ = sleep_until => break Ok(()),
            _ = poll.tick() => {
                if external_stop.as_ref().is_some_and(|f| f.load(Ordering::Relaxed)) {
                    break Ok(());
                }
                continue;
            }
        };
        match out {
            Some(PhysicsOutput::Snapshot(p)) => {
                pubs.publish(&shared, &statics, &p, &world, &prefix, &contact_frames);
                latest_tx.send_replace(Some(p));
            }
            Some(PhysicsOutput::Failed(e)) => break Err(NodeError::Physics(e)),
            None => break Err(NodeError::Physics("the physics thread stopped".into())),
        }
    };
    stop.store(true, Ordering::Relaxed);
    drop(out_rx); // unblocks a lockstep physics thread waiting to send
    let _ = tokio::task::spawn_blocking(move || thread.join()).await;
    log::info!("rheograsp node stopped");
    result
}

async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {},
                    _ = term.recv() => {},
                }
            }
            Err(_) => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

fn stamp_of(t: &Time) -> Option<i64> {
    let ns = t.to_nanos();
    (ns != 0).then_some(ns)
}

/// Topic of position commands (relative to the namespace).
const JOINT_COMMAND: &str = "rheograsp/joint_command";
/// Topic of joint trajectories (relative to the namespace).
const JOINT_TRAJECTORY: &str = "rheograsp/joint_trajectory";

/// A publisher of `name` (resolved in the namespace) with QoS `q`.
fn publisher<M: RosMessage + ros2_client::Message>(
    node: &mut ros2_client::Node,
    s: &Shared,
    name: &str,
    q: ros2_client::QosProfile,
) -> Result<ros2_client::dds::Publisher<M>, NodeError> {
    let topic = node
        .create_topic(&s.name(name)?, message_type_name::<M>(), &q)
        .map_err(dds(format!("topic {name}")))?;
    node.create_publisher::<M>(&topic, Some(q))
        .map_err(dds(format!("publisher {name}")))
}

/// A subscription to `name` with the ROS 2 default QoS.
fn subscription<M: RosMessage + ros2_client::Message + 'static>(
    node: &mut ros2_client::Node,
    s: &Shared,
    name: &str,
) -> Result<ros2_client::Subscription<M>, NodeError> {
    let q = qos::ros_default();
    let t = node
        .create_topic(&s.name(name)?, message_type_name::<M>(), &q)
        .map_err(dds(format!("topic {name}")))?;
    node.create_subscription::<M>(&t, Some(q))
        .map_err(dds(format!("subscription {name}")))
}

/// Hand every message of `sub` to `handle`; undecodable ones are counted.
fn spawn_subscription_task<M: RosMessage + ros2_client::Message + Send + Sync + 'static>(
    sub: ros2_client::Subscription<M>,
    s: Arc<Shared>,
    topic: &'static str,
    handle: fn(&Shared, &str, &M),
) {
    tokio::spawn(async move {
        let mut stream = std::pin::pin!(sub.async_stream());
        while let Some(r) = stream.next().await {
            match r {
                Ok((msg, _info)) => handle(&s, topic, &msg),
                Err(e) => s.reject(
                    topic,
                    &Rejection {
                        kind: RejectKind::Undecodable,
                        message: format!("{e:?}"),
                    },
                ),
            }
        }
    });
}

fn handle_joint_trajectory(s: &Shared, topic: &str, msg: &JointTrajectory) {
    match trajectory_from(s, msg) {
        Ok(trajectory) => {
            let seq = s.next_seq();
            let start_ns = stamp_of(&msg.header.stamp);
            let input = PhysicsInput::Trajectory {
                seq,
                trajectory,
                start_ns,
            };
            if s.offer(topic, input).is_ok() {
                s.accepted.fetch_add(1, Ordering::Relaxed);
            }
        }
        Err(r) => s.reject(topic, &r),
    }
}

fn handle_joint_command(s: &Shared, topic: &str, msg: &JointState) {
    match validate::joint_command_from_state(
        &s.joint_names,
        &msg.name,
        &msg.position,
        &msg.velocity,
        &msg.effort,
    ) {
        Ok(cmd) => {
            let seq = s.next_seq();
            if s.offer(topic, PhysicsInput::Command { seq, cmd }).is_ok() {
                s.accepted.fetch_add(1, Ordering::Relaxed);
            }
        }
        Err(r) => s.reject(topic, &r),
    }
}

/// Validate a `JointTrajectory` message against the joints and limits.
pub fn trajectory_from(
    s: &Shared,
    msg: &JointTrajectory,
) -> Result<super::trajectory::Trajectory, Rejection> {
    let points: Vec<validate::RawPoint<'_>> = msg
        .points
        .iter()
        .map(|p| validate::RawPoint {
            positions: &p.positions,
            velocities: &p.velocities,
            accelerations: &p.accelerations,
            effort: &p.effort,
            time_from_start: p.time_from_start.to_nanos() as f64 * 1e-9,
        })
        .collect();
    validate::trajectory_from_msg(
        &s.joint_names,
        &msg.joint_names,
        &points,
        validate::TrajectoryLimits {
            max_duration: s.cfg.trajectory.max_duration,
            max_points: s.cfg.trajectory.max_points,
        },
    )
}

struct Publishers {
    joint_states: ros2_client::dds::Publisher<JointState>,
    tf: ros2_client::dds::Publisher<TFMessage>,
    clock: Option<ros2_client::dds::Publisher<Clock>>,
    contacts: Vec<ros2_client::dds::Publisher<WrenchStamped>>,
    support: ros2_client::dds::Publisher<WrenchStamped>,
    mesh: ros2_client::dds::Publisher<Marker>,
    nodes: ros2_client::dds::Publisher<PointCloud2>,
}

fn count<T, E>(s: &Shared, r: Result<T, E>) {
    if r.is_err() {
        s.publish_failures.fetch_add(1, Ordering::Relaxed);
    }
}

impl Publishers {
    fn publish(
        &self,
        s: &Shared,
        st: &Statics,
        p: &Published,
        world: &str,
        prefix: &str,
        contact_frames: &[String],
    ) {
        let snap = &p.snapshot;
        let stamp = p.stamp_ns;
        if let Some(clock) = &self.clock {
            count(
                s,
                clock.publish(Clock {
                    clock: Time::from_nanos(stamp),
                }),
            );
        }
        count(
            s,
            self.joint_states
                .publish(convert::joint_state(snap, &st.joint_names, stamp)),
        );
        count(
            s,
            self.tf
                .publish(convert::tf_moving(snap, &st.frames, prefix, stamp)),
        );
        for ((pubr, c), frame) in self.contacts.iter().zip(&snap.contacts).zip(contact_frames) {
            count(s, pubr.publish(convert::contact_wrench(c, frame, stamp)));
        }
        let world = format!("{prefix}{world}");
        count(
            s,
            self.support
                .publish(convert::support_wrench(snap, &world, stamp)),
        );
        if p.mesh_due {
            count(
                s,
                self.mesh.publish(convert::mesh_marker(snap, &world, stamp)),
            );
            count(
                s,
                self.nodes.publish(convert::node_cloud(snap, &world, stamp)),
            );
        }
    }
}

fn kv(key: &str, value: impl ToString) -> KeyValue {
    KeyValue {
        key: key.into(),
        value: value.to_string(),
    }
}

/// The `/diagnostics` message: one status "rheograsp: physics" with the
/// measured rate, step times, and every counter. Level WARN (1) when the
/// rate is below 90 % of `physics_rate` in real time or commands were
/// rejected since the last message.
fn diagnostics_message(s: &Shared, measured_rate: f64) -> DiagnosticArray {
    let st = &s.stats;
    let n = st.window_steps.swap(0, Ordering::Relaxed);
    let sum = st.window_step_ns.swap(0, Ordering::Relaxed);
    let max = st.window_step_max_ns.swap(0, Ordering::Relaxed);
    let mean_us = if n > 0 {
        sum as f64 / n as f64 * 1e-3
    } else {
        0.0
    };
    let mut values = vec![
        kv("physics rate (Hz)", format!("{measured_rate:.1}")),
        kv("target rate (Hz)", s.cfg.clock.physics_rate),
        kv("step time mean (us)", format!("{mean_us:.1}")),
        kv("step time max (us)", format!("{:.1}", max as f64 * 1e-3)),
        kv("steps", st.steps.load(Ordering::Relaxed)),
        kv("overruns", st.overruns.load(Ordering::Relaxed)),
        kv(
            "snapshots dropped",
            st.snapshots_dropped.load(Ordering::Relaxed),
        ),
        kv("commands accepted", s.accepted.load(Ordering::Relaxed)),
        kv(
            "commands applied",
            st.commands_applied.load(Ordering::Relaxed),
        ),
        kv("resets", st.resets.load(Ordering::Relaxed)),
        kv(
            "publish failures",
            s.publish_failures.load(Ordering::Relaxed),
        ),
    ];
    let mut rejected_total = st.commands_rejected.load(Ordering::Relaxed);
    for kind in RejectKind::ALL {
        let v = if kind == RejectKind::Simulation {
            st.commands_rejected.load(Ordering::Relaxed)
        } else {
            let v = s.rejected(kind);
            rejected_total += v;
            v
        };
        values.push(kv(kind.key(), v));
    }
    for (key, v) in st.hook_rejections.counts() {
        rejected_total += v;
        values.push(kv(key, v));
    }
    values.push(kv("rejected total", rejected_total));
    let slow =
        s.cfg.clock.mode == ClockMode::Realtime && measured_rate < 0.9 * s.cfg.clock.physics_rate;
    let (level, message) = if slow {
        (
            1u8,
            format!("physics at {measured_rate:.0} Hz, below target"),
        )
    } else if rejected_total > 0 {
        (
            0u8,
            format!("running; {rejected_total} commands rejected so far"),
        )
    } else {
        (0u8, "running".to_string())
    };
    let stamp = match s.cfg.clock.mode {
        ClockMode::Realtime => wall_ns(),
        ClockMode::Lockstep => s.latest.borrow().as_ref().map_or(0, |p| p.stamp_ns),
    };
    DiagnosticArray {
        header: convert::header(stamp, ""),
        status: vec![DiagnosticStatus {
            level,
            name: "rheograsp: physics".into(),
            message,
            hardware_id: "rheograsp".into(),
            values,
        }],
    }
}

/// Type names of what the node publishes (for docs and tests).
pub fn published_types() -> Vec<(&'static str, &'static str)> {
    vec![
        ("joint_states", JointState::TYPE_NAME),
        ("/tf", TFMessage::TYPE_NAME),
        ("/tf_static", TFMessage::TYPE_NAME),
        ("robot_description", RosString::TYPE_NAME),
        ("/clock", Clock::TYPE_NAME),
        ("rheograsp/contact/<link>", WrenchStamped::TYPE_NAME),
        ("rheograsp/support_wrench", WrenchStamped::TYPE_NAME),
        ("rheograsp/mesh", Marker::TYPE_NAME),
        ("rheograsp/nodes", PointCloud2::TYPE_NAME),
        ("/diagnostics", DiagnosticArray::TYPE_NAME),
    ]
}
