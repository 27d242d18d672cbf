//! The node's iceoryx2 channel for co-located planners: a [`StepHook`] on
//! the physics thread that publishes one [`StateSample`] on
//! `<prefix>/state` after every physics step (then notifies
//! `<prefix>/state/event`) and applies the [`CommandSample`]s of
//! `<prefix>/command` before every step, with [`crate::shm`]'s
//! [`StatePublisher`] and [`CommandSubscriber`]. Dead iceoryx2 nodes (a
//! `kill -9`ed rheograsp or planner) are cleaned up when it starts
//! (`shm.cleanup_dead_nodes`).

use super::physics::PhysicsStats;
use super::physics::{HookContext, HookFactory, StepHook};
use super::sim::{JointCommand, JointTarget, Rejected, Snapshot};
use crate::shm::{
    CommandSample, CommandSubscriber, RejectCounts, ShmConfig, StatePublisher, MAX_JOINTS,
    MAX_LINKS, MAX_NODES, STATE_FLAG_CONTACT,
};
use std::time::{Duration, Instant};

/// Warnings about rejected iceoryx2 commands at most this often.
const WARN_EVERY: Duration = Duration::from_secs(1);

/// The hook (see the module docs).
pub struct ShmHook {
    state: StatePublisher,
    commands: CommandSubscriber,
    actuated: Vec<bool>,
    /// seq of the last command the simulation accepted (0: none).
    last_applied: u64,
    last_warn: Option<Instant>,
    publish_errors: u64,
    stats: std::sync::Arc<PhysicsStats>,
    reported: RejectCounts,
}

/// The `/diagnostics` keys of iceoryx2 command rejections, with their
/// counts in `c`.
pub fn rejection_keys(c: &RejectCounts) -> [(&'static str, u64); 6] {
    [
        ("iceoryx2 rejected joint count", c.joint_count),
        ("iceoryx2 rejected mode", c.mode),
        ("iceoryx2 rejected non-finite target", c.non_finite_target),
        ("iceoryx2 rejected bad effort", c.bad_effort),
        ("iceoryx2 rejected seq not increasing", c.seq_not_increasing),
        ("iceoryx2 receive errors", c.receive_error),
    ]
}

impl ShmHook {
    /// Open the services of `config` for a simulation described by `ctx`.
    pub fn new(config: &ShmConfig, ctx: &HookContext) -> Result<Self, String> {
        let n = ctx.joint_names.len();
        if n > MAX_JOINTS || ctx.contact_links.len() > MAX_LINKS {
            return Err(format!(
                "iceoryx2: the simulation has {n} joints and {} contact links; \
                 StateSample holds at most {MAX_JOINTS} and {MAX_LINKS}",
                ctx.contact_links.len()
            ));
        }
        let state = StatePublisher::new(config).map_err(|e| format!("iceoryx2: {e}"))?;
        let commands = CommandSubscriber::new(config, n).map_err(|e| format!("iceoryx2: {e}"))?;
        let (a, b) = (state.cleanup_report(), commands.cleanup_report());
        if a.cleaned + b.cleaned > 0 || b.failed > 0 {
            log::info!(
                "iceoryx2: removed the resources of {} dead node(s) ({} could not be cleaned: \
                 another user's, or being cleaned by another process)",
                a.cleaned + b.cleaned,
                b.failed
            );
        }
        log::info!(
            "iceoryx2: publishing {} and {}, subscribed to {}",
            config.state_service(),
            config.state_event_service(),
            config.command_service()
        );
        let reported = RejectCounts::default();
        for (key, n) in rejection_keys(&reported) {
            ctx.stats.hook_rejections.set(key, n);
        }
        Ok(Self {
            state,
            commands,
            actuated: ctx.actuated.clone(),
            last_applied: 0,
            last_warn: None,
            publish_errors: 0,
            stats: ctx.stats.clone(),
            reported,
        })
    }

    /// A factory for [`super::RunOptions::hooks`] / the node itself.
    pub fn factory(config: ShmConfig) -> HookFactory {
        Box::new(move |ctx: &HookContext| {
            Ok(Box::new(ShmHook::new(&config, ctx)?) as Box<dyn StepHook>)
        })
    }

    fn warn(&mut self, what: String) {
        let now = Instant::now();
        if self.last_warn.is_none_or(|t| now - t >= WARN_EVERY) {
            self.last_warn = Some(now);
            log::warn!("{what}");
        }
    }
}

/// A [`CommandSample`] (validated by [`CommandSubscriber`]) as targets of
/// the actuated joints: `max_effort` NaN = the URDF limit; mimic joints'
/// entries are ignored (they follow their leader).
pub fn command_from_sample(c: &CommandSample, actuated: &[bool]) -> JointCommand {
    let n = (c.n_joints as usize).min(actuated.len());
    JointCommand {
        targets: (0..n)
            .filter(|&j| actuated[j])
            .map(|j| JointTarget {
                joint: j,
                position: c.joint_target[j],
                max_effort: (!c.max_effort[j].is_nan()).then_some(c.max_effort[j]),
            })
            .collect(),
    }
}

impl StepHook for ShmHook {
    fn before_step(&mut self, commands: &mut Vec<(u64, JointCommand)>) {
        while let Some(r) = self.commands.poll() {
            match r {
                Ok(c) => commands.push((c.seq, command_from_sample(&c, &self.actuated))),
                Err(e) => {
                    let total = self.commands.rejections().total();
                    self.warn(format!(
                        "iceoryx2 command rejected: {e} ({total} rejected so far)"
                    ));
                }
            }
        }
        let counts = self.commands.rejections();
        if counts != self.reported {
            for (key, n) in rejection_keys(&counts) {
                self.stats.hook_rejections.set(key, n);
            }
            self.reported = counts;
        }
    }

    fn applied(&mut self, seq: u64, result: Result<(), &Rejected>) {
        match result {
            Ok(()) => self.last_applied = self.last_applied.max(seq),
            Err(e) => self.warn(format!("iceoryx2 command {seq} rejected: {e}")),
        }
    }

    fn after_step(&mut self, snap: &Snapshot, _stamp_ns: i64) {
        let command_seq = self.last_applied;
        let r = self.state.publish(|s| fill_state(s, snap, command_seq));
        if let Err(e) = r {
            self.publish_errors += 1;
            let n = self.publish_errors;
            self.warn(format!("iceoryx2 state not published: {e} ({n} so far)"));
        }
    }
}

/// Writes `snap` into a zeroed sample: stamp = simulation time (ns), seq =
/// physics step, joints in `/joint_states` order, link wrenches (force then
/// torque about the link origin, world frame) in contact-link order, node
/// positions (f32, world frame) and contact flags, at most [`MAX_NODES`].
pub fn fill_state(s: &mut crate::shm::StateSample, snap: &Snapshot, command_seq: u64) {
    s.stamp_ns = (snap.time * 1e9).round().max(0.0) as u64;
    s.seq = snap.step;
    s.command_seq = command_seq;
    let nj = snap.joint_position.len().min(MAX_JOINTS);
    s.n_joints = nj as u32;
    s.joint_position[..nj].copy_from_slice(&snap.joint_position[..nj]);
    s.joint_velocity[..nj].copy_from_slice(&snap.joint_velocity[..nj]);
    s.joint_effort[..nj].copy_from_slice(&snap.joint_effort[..nj]);
    let nl = snap.contacts.len().min(MAX_LINKS);
    s.n_links = nl as u32;
    let mut touching = false;
    for (w, c) in s.link_wrench.iter_mut().zip(&snap.contacts) {
        w[..3].copy_from_slice(c.f_W.as_slice());
        w[3..].copy_from_slice(c.tau_W.as_slice());
        touching |= c.touching;
    }
    s.flags = if touching { STATE_FLAG_CONTACT } else { 0 };
    s.support_wrench[..3].copy_from_slice(snap.support_force_W.as_slice());
    s.support_wrench[3..].copy_from_slice(snap.support_torque_W.as_slice());
    let nn = snap.node_positions.len().min(MAX_NODES);
    s.n_nodes = nn as u32;
    for (d, p) in s.node_position.iter_mut().zip(&snap.node_positions) {
        *d = [p[0] as f32, p[1] as f32, p[2] as f32];
    }
    for (d, &c) in s.node_contact.iter_mut().zip(&snap.node_contact) {
        *d = u8::from(c);
    }
}
