//! Node side of `<prefix>/command`: receive and validate planner commands.

use core::fmt;

use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use super::config::{ShmConfig, ShmError};
use super::layout::{CommandSample, COMMAND_MODE_POSITION, MAX_JOINTS};
use super::node::{cleanup_dead_nodes, create_node, service_err, service_name, CleanupReport};

/// Why a command was not applied.
#[derive(Debug, Clone, PartialEq)]
pub enum CommandRejection {
    /// `n_joints` is not the node's joint count (or exceeds [`MAX_JOINTS`]).
    JointCount {
        /// `n_joints` of the sample.
        got: u32,
        /// The node's joint count.
        expected: u32,
    },
    /// `mode` is not a known mode (only 0, position targets, is).
    Mode(u32),
    /// `joint_target[joint]` is NaN or infinite.
    NonFiniteTarget {
        /// Joint index.
        joint: usize,
        /// The value.
        value: f64,
    },
    /// `max_effort[joint]` is negative or infinite (NaN, "URDF limit", is accepted).
    BadEffort {
        /// Joint index.
        joint: usize,
        /// The value.
        value: f64,
    },
    /// `seq` is not greater than the last accepted `seq` of the same sender.
    SeqNotIncreasing {
        /// `seq` of the sample.
        seq: u64,
        /// Last accepted `seq` of this sender.
        last: u64,
    },
    /// iceoryx2 failed to deliver a sample.
    Receive(String),
}

impl fmt::Display for CommandRejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::JointCount { got, expected } => {
                write!(f, "n_joints is {got}, expected {expected}")
            }
            Self::Mode(m) => write!(f, "mode is {m}, expected 0 (position targets)"),
            Self::NonFiniteTarget { joint, value } => {
                write!(f, "joint_target[{joint}] is {value}, expected a finite value")
            }
            Self::BadEffort { joint, value } => write!(
                f,
                "max_effort[{joint}] is {value}, expected >= 0 and finite, or NaN for the URDF limit"
            ),
            Self::SeqNotIncreasing { seq, last } => write!(
                f,
                "seq {seq} is not greater than the sender's last seq {last}"
            ),
            Self::Receive(e) => write!(f, "receive failed: {e}"),
        }
    }
}

/// Rejected commands by reason (for `/diagnostics`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RejectCounts {
    /// [`CommandRejection::JointCount`].
    pub joint_count: u64,
    /// [`CommandRejection::Mode`].
    pub mode: u64,
    /// [`CommandRejection::NonFiniteTarget`].
    pub non_finite_target: u64,
    /// [`CommandRejection::BadEffort`].
    pub bad_effort: u64,
    /// [`CommandRejection::SeqNotIncreasing`].
    pub seq_not_increasing: u64,
    /// [`CommandRejection::Receive`].
    pub receive_error: u64,
}

impl RejectCounts {
    /// All rejections.
    pub fn total(&self) -> u64 {
        self.joint_count
            + self.mode
            + self.non_finite_target
            + self.bad_effort
            + self.seq_not_increasing
            + self.receive_error
    }

    fn count(&mut self, r: &CommandRejection) {
        match r {
            CommandRejection::JointCount { .. } => self.joint_count += 1,
            CommandRejection::Mode(_) => self.mode += 1,
            CommandRejection::NonFiniteTarget { .. } => self.non_finite_target += 1,
            CommandRejection::BadEffort { .. } => self.bad_effort += 1,
            CommandRejection::SeqNotIncreasing { .. } => self.seq_not_increasing += 1,
            CommandRejection::Receive(_) => self.receive_error += 1,
        }
    }
}

/// Checks a command's contents for a node with `expected_joints` joints
/// (everything but the per-sender `seq` order, which needs the sender).
pub fn validate_command(c: &CommandSample, expected_joints: u32) -> Result<(), CommandRejection> {
    if c.n_joints != expected_joints || c.n_joints as usize > MAX_JOINTS {
        return Err(CommandRejection::JointCount {
            got: c.n_joints,
            expected: expected_joints,
        });
    }
    if c.mode != COMMAND_MODE_POSITION {
        return Err(CommandRejection::Mode(c.mode));
    }
    let n = c.n_joints as usize;
    if let Some(j) = (0..n).find(|&j| !c.joint_target[j].is_finite()) {
        return Err(CommandRejection::NonFiniteTarget {
            joint: j,
            value: c.joint_target[j],
        });
    }
    if let Some(j) = (0..n).find(|&j| {
        let e = c.max_effort[j];
        !e.is_nan() && (e < 0.0 || e.is_infinite())
    }) {
        return Err(CommandRejection::BadEffort {
            joint: j,
            value: c.max_effort[j],
        });
    }
    Ok(())
}

/// Senders whose last `seq` is remembered; the least recently heard is
/// forgotten beyond this (a forgotten sender starts afresh).
const MAX_TRACKED_SENDERS: usize = 64;

/// Receives [`CommandSample`]s from `<prefix>/command` without blocking.
///
/// Every received sample is validated ([`validate_command`], and `seq`
/// strictly increasing per sending publisher, so a restarted planner may start
/// again at 1). Rejected samples are counted by reason in
/// [`rejections`](Self::rejections); the last one is kept for a warning.
pub struct CommandSubscriber {
    subscriber: Subscriber<ipc::Service, CommandSample, ()>,
    node: Node<ipc::Service>,
    expected_joints: u32,
    /// (sender, last accepted seq, last heard tick)
    senders: Vec<(UniquePublisherId, u64, u64)>,
    tick: u64,
    accepted: u64,
    counts: RejectCounts,
    last_rejection: Option<CommandRejection>,
    cleanup: CleanupReport,
}

impl CommandSubscriber {
    /// Creates or opens `<prefix>/command` for a node with `expected_joints`
    /// joints (1..=32), after removing resources of dead nodes if
    /// `config.cleanup_dead_nodes`.
    pub fn new(config: &ShmConfig, expected_joints: usize) -> Result<Self, ShmError> {
        config.validate()?;
        if !(1..=MAX_JOINTS).contains(&expected_joints) {
            return Err(ShmError::Config {
                field: "expected_joints",
                expected: format!("in 1..={MAX_JOINTS}, got {expected_joints}"),
            });
        }
        let service = config.command_service();
        let node = create_node(&config.node_name, &service)?;
        let cleanup = if config.cleanup_dead_nodes {
            cleanup_dead_nodes(&node)
        } else {
            CleanupReport::default()
        };
        let pubsub = node
            .service_builder(&service_name(&service)?)
            .publish_subscribe::<CommandSample>()
            .enable_safe_overflow(true)
            .history_size(0)
            .subscriber_max_buffer_size(config.command_buffer)
            .subscriber_max_borrowed_samples(1)
            .max_publishers(config.command_publishers)
            .max_subscribers(2)
            .max_nodes(config.command_publishers + 2)
            .open_or_create()
            .map_err(|e| service_err(&service, "create or open", e))?;
        let subscriber = pubsub
            .subscriber_builder()
            .buffer_size(config.command_buffer)
            .create()
            .map_err(|e| service_err(&service, "create subscriber", e))?;
        Ok(Self {
            subscriber,
            node,
            expected_joints: expected_joints as u32,
            senders: Vec::new(),
            tick: 0,
            accepted: 0,
            counts: RejectCounts::default(),
            last_rejection: None,
            cleanup,
        })
    }

    /// The next queued sample, validated: `None` when the queue is empty.
    pub fn poll(&mut self) -> Option<Result<CommandSample, CommandRejection>> {
        let (command, origin) = match self.subscriber.receive() {
            Ok(Some(sample)) => (*sample.payload(), sample.origin()),
            Ok(None) => return None,
            Err(e) => return Some(Err(self.reject(CommandRejection::Receive(format!("{e:?}"))))),
        };
        if let Err(r) = validate_command(&command, self.expected_joints) {
            return Some(Err(self.reject(r)));
        }
        self.tick += 1;
        let tick = self.tick;
        match self.senders.iter_mut().find(|s| s.0 == origin) {
            Some(s) if command.seq <= s.1 => {
                let last = s.1;
                return Some(Err(self.reject(CommandRejection::SeqNotIncreasing {
                    seq: command.seq,
                    last,
                })));
            }
            Some(s) => {
                s.1 = command.seq;
                s.2 = tick;
            }
            None => {
                if command.seq == 0 {
                    return Some(Err(
                        self.reject(CommandRejection::SeqNotIncreasing { seq: 0, last: 0 })
                    ));
                }
                if self.senders.len() == MAX_TRACKED_SENDERS {
                    let oldest = (0..self.senders.len())
                        .min_by_key(|&i| self.senders[i].2)
                        .unwrap_or(0);
                    self.senders.swap_remove(oldest);
                }
                self.senders.push((origin, command.seq, tick));
            }
        }
        self.accepted += 1;
        Some(Ok(command))
    }

    /// The next valid command, skipping (and counting) rejected ones; `None`
    /// when the queue holds no valid command.
    pub fn try_recv(&mut self) -> Option<CommandSample> {
        loop {
            match self.poll()? {
                Ok(c) => return Some(c),
                Err(_) => continue,
            }
        }
    }

    /// Drains the queue and returns the newest valid command (what a
    /// position controller applies once per step).
    pub fn try_recv_latest(&mut self) -> Option<CommandSample> {
        let mut latest = None;
        while let Some(c) = self.try_recv() {
            latest = Some(c);
        }
        latest
    }

    fn reject(&mut self, r: CommandRejection) -> CommandRejection {
        self.counts.count(&r);
        self.last_rejection = Some(r.clone());
        r
    }

    /// Rejected samples by reason since creation.
    pub fn rejections(&self) -> RejectCounts {
        self.counts
    }

    /// The most recent rejection, taken (for a rate-limited warning).
    pub fn take_last_rejection(&mut self) -> Option<CommandRejection> {
        self.last_rejection.take()
    }

    /// Valid commands returned since creation.
    pub fn accepted(&self) -> u64 {
        self.accepted
    }

    /// What the dead-node cleanup at creation did.
    pub fn cleanup_report(&self) -> CleanupReport {
        self.cleanup
    }

    /// The iceoryx2 node.
    pub fn iceoryx2_node(&self) -> &Node<ipc::Service> {
        &self.node
    }
}
