//! Action servers: `control_msgs/action/GripperCommand` (as ros2_controllers'
//! gripper_action_controller) and `control_msgs/action/FollowJointTrajectory`
//! (as joint_trajectory_controller, the interface MoveIt drives).
//!
//! Goals are judged on the snapshots coming from the physics thread, in
//! simulation time, so lockstep and real time behave alike.

use super::physics::{PhysicsInput, Published};
use super::qos;
use super::ros::{trajectory_from, NodeError, Shared};
use super::sim::{JointCommand, JointTarget};
use super::validate::{RejectKind, Rejection};
use crate::ros::msg::control_msgs::{
    FollowJointTrajectoryFeedback, FollowJointTrajectoryGoal, FollowJointTrajectoryResult,
    GripperCommandFeedback, GripperCommandGoal, GripperCommandResult,
};
use crate::ros::msg::trajectory_msgs::JointTrajectoryPoint;
use ros2_client::action::{AsyncActionServer, ExecutingGoalHandle, GoalEndStatus, GoalId};
use ros2_client::{ActionTypeName, Node, ServiceMapping};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The GripperCommand server type.
pub type GripperServer =
    AsyncActionServer<GripperCommandGoal, GripperCommandResult, GripperCommandFeedback>;
/// The FollowJointTrajectory server type.
pub type TrajectoryServer = AsyncActionServer<
    FollowJointTrajectoryGoal,
    FollowJointTrajectoryResult,
    FollowJointTrajectoryFeedback,
>;

/// Name of the GripperCommand action (relative to the namespace).
const GRIPPER_ACTION: &str = "rheograsp/gripper_cmd";
/// Name of the FollowJointTrajectory action (relative to the namespace).
const TRAJECTORY_ACTION: &str = "rheograsp/follow_joint_trajectory";

/// How long a finished goal waits for its client's result request.
const RESULT_WAIT: Duration = Duration::from_secs(30);
/// How long a goal waits for a snapshot before giving up (physics gone).
const SNAPSHOT_WAIT: Duration = Duration::from_secs(10);

/// Create action server `name` (resolved in the namespace) of type
/// `control_msgs/action/<action>` with the action QoS of [`qos::action_server`].
fn create_action_server<G, R, F>(
    node: &mut Node,
    mapping: ServiceMapping,
    s: &Shared,
    name: &str,
    action: &str,
) -> Result<AsyncActionServer<G, R, F>, NodeError>
where
    G: ros2_client::Message + Clone + 'static,
    R: ros2_client::Message + Clone + 'static,
    F: ros2_client::Message + 'static,
{
    let server = node
        .create_action_server(
            mapping,
            &s.name(name)?,
            &ActionTypeName::new("control_msgs", action),
            qos::action_server(),
        )
        .map_err(|e| NodeError::Dds {
            what: format!("action server {name}"),
            message: format!("{e:?}"),
        })?;
    Ok(AsyncActionServer::new(server))
}

/// Create `rheograsp/gripper_cmd`.
pub fn create_gripper_server(
    node: &mut Node,
    mapping: ServiceMapping,
    s: &Shared,
) -> Result<GripperServer, NodeError> {
    create_action_server(node, mapping, s, GRIPPER_ACTION, "GripperCommand")
}

/// Create `rheograsp/follow_joint_trajectory`.
pub fn create_trajectory_server(
    node: &mut Node,
    mapping: ServiceMapping,
    s: &Shared,
) -> Result<TrajectoryServer, NodeError> {
    create_action_server(node, mapping, s, TRAJECTORY_ACTION, "FollowJointTrajectory")
}

/// Cancel flags of the executing goals.
#[derive(Default)]
struct Cancels(Mutex<BTreeMap<GoalId, Arc<AtomicBool>>>);

impl Cancels {
    fn register(&self, id: GoalId) -> Arc<AtomicBool> {
        let f = Arc::new(AtomicBool::new(false));
        self.0.lock().expect("cancel map").insert(id, f.clone());
        f
    }
    fn remove(&self, id: &GoalId) {
        self.0.lock().expect("cancel map").remove(id);
    }
    fn cancel(&self, id: &GoalId) -> bool {
        match self.0.lock().expect("cancel map").get(id) {
            Some(f) => {
                f.store(true, Ordering::Relaxed);
                true
            }
            None => false,
        }
    }
}

macro_rules! cancel_task {
    ($server:expr, $cancels:expr, $label:expr) => {{
        let server = $server.clone();
        let cancels = $cancels.clone();
        tokio::spawn(async move {
            loop {
                match server.receive_cancel_request().await {
                    Ok(handle) => {
                        let goals: Vec<GoalId> =
                            handle.goals().filter(|g| cancels.cancel(g)).collect();
                        if let Err(e) = server
                            .respond_to_cancel_requests(&handle, goals.into_iter())
                            .await
                        {
                            log::warn!("{}: cancel response failed: {e:?}", $label);
                        }
                    }
                    Err(e) => log::warn!("{}: bad cancel request: {e:?}", $label),
                }
            }
        });
    }};
}

/// Position targets for `joints`, the target of joint `j` being
/// `position(j)`.
fn command(
    joints: &[usize],
    position: impl Fn(usize) -> f64,
    max_effort: Option<f64>,
) -> JointCommand {
    JointCommand {
        targets: joints
            .iter()
            .map(|&joint| JointTarget {
                joint,
                position: position(joint),
                max_effort,
            })
            .collect(),
    }
}

/// Hold `joints` where they are (`positions`: every joint's position), as
/// a canceled goal does in the ros2_controllers.
fn hold(s: &Shared, label: &str, joints: &[usize], positions: &[f64], max_effort: Option<f64>) {
    let seq = s.next_seq();
    let cmd = command(joints, |j| positions[j], max_effort);
    let _ = s.offer(label, PhysicsInput::Command { seq, cmd });
}

/// Wait for the next snapshot (None: physics gone or silent too long).
async fn next_snapshot(
    rx: &mut tokio::sync::watch::Receiver<Option<Published>>,
) -> Option<Published> {
    match tokio::time::timeout(SNAPSHOT_WAIT, rx.changed()).await {
        Ok(Ok(())) => rx.borrow_and_update().clone(),
        _ => None,
    }
}

async fn finish<G, R, F>(
    server: &AsyncActionServer<G, R, F>,
    handle: ExecutingGoalHandle<G>,
    status: GoalEndStatus,
    result: R,
    label: &str,
) where
    G: ros2_client::Message + Clone + 'static,
    R: ros2_client::Message + Clone + 'static,
    F: ros2_client::Message,
{
    match tokio::time::timeout(
        RESULT_WAIT,
        server.send_result_response(handle, status, result),
    )
    .await
    {
        Ok(Ok(())) => {}
        Ok(Err(e)) => log::warn!("{label}: cannot send the result: {e:?}"),
        Err(_) => log::warn!(
            "{label}: the client did not ask for the result within {} s; dropped",
            RESULT_WAIT.as_secs()
        ),
    }
}

/// Serve GripperCommand goals until the node stops. A new goal preempts
/// the executing one (which ends canceled), as in
/// gripper_action_controller.
pub async fn run_gripper_server(server: GripperServer, s: Arc<Shared>) {
    let server = Arc::new(server);
    let cancels = Arc::new(Cancels::default());
    cancel_task!(server, cancels, GRIPPER_ACTION);
    let generation = Arc::new(AtomicU64::new(0));
    let label = GRIPPER_ACTION;
    loop {
        let new_goal = match server.receive_new_goal().await {
            Ok(h) => h,
            Err(e) => {
                log::warn!("{label}: bad goal request: {e:?}");
                continue;
            }
        };
        let Some(goal) = server.get_new_goal(new_goal) else {
            continue;
        };
        let c = goal.command;
        if !c.position.is_finite() || !c.max_effort.is_finite() {
            s.reject(
                label,
                &Rejection {
                    kind: RejectKind::NonFinite,
                    message: format!(
                        "goal position {} / max_effort {} not finite",
                        c.position, c.max_effort
                    ),
                },
            );
            let _ = server.reject_goal(new_goal).await;
            continue;
        }
        let Ok(accepted) = server.accept_goal(new_goal).await else {
            continue;
        };
        let Ok(executing) = server.start_executing_goal(accepted).await else {
            continue;
        };
        let my_gen = generation.fetch_add(1, Ordering::SeqCst) + 1;
        let cancel = cancels.register(executing.goal_id());
        let (server, s, cancels, generation) = (
            server.clone(),
            s.clone(),
            cancels.clone(),
            generation.clone(),
        );
        tokio::spawn(async move {
            let id = executing.goal_id();
            let (status, result) =
                execute_gripper(&server, &s, executing, goal, &cancel, &generation, my_gen).await;
            cancels.remove(&id);
            finish(&server, executing, status, result, label).await;
        });
    }
}

async fn execute_gripper(
    server: &GripperServer,
    s: &Shared,
    handle: ExecutingGoalHandle<GripperCommandGoal>,
    goal: GripperCommandGoal,
    cancel: &AtomicBool,
    generation: &AtomicU64,
    my_gen: u64,
) -> (GoalEndStatus, GripperCommandResult) {
    let g = &s.cfg.gripper;
    let joints: Vec<usize> = g
        .joints
        .iter()
        .filter_map(|n| s.joint_names.iter().position(|k| k == n))
        .collect();
    let j0 = joints[0];
    let target = goal.command.position;
    let max_effort = (goal.command.max_effort > 0.0).then_some(goal.command.max_effort);
    let mut rx = s.latest.clone();
    let current = |p: &Published| GripperCommandResult {
        position: p.snapshot.joint_position[j0],
        effort: p.snapshot.joint_effort[j0],
        stalled: false,
        reached_goal: false,
    };
    let seq = s.next_seq();
    let cmd = command(&joints, |_| target, max_effort);
    if s.offer(GRIPPER_ACTION, PhysicsInput::Command { seq, cmd })
        .is_err()
    {
        let r = rx.borrow().as_ref().map(current).unwrap_or_default();
        return (GoalEndStatus::Aborted, r);
    }
    let monitor_period = 1.0 / g.action_monitor_rate;
    let mut last_move: Option<f64> = None;
    let mut last_feedback = f64::NEG_INFINITY;
    let mut last = None;
    loop {
        let Some(p) = next_snapshot(&mut rx).await else {
            return (GoalEndStatus::Aborted, last.unwrap_or_default());
        };
        let mut r = current(&p);
        last = Some(r);
        if generation.load(Ordering::SeqCst) != my_gen || cancel.load(Ordering::Relaxed) {
            // preempted or canceled: hold where it is (not for preemption,
            // where the new goal already set its target)
            if cancel.load(Ordering::Relaxed) {
                hold(
                    s,
                    GRIPPER_ACTION,
                    &joints,
                    &p.snapshot.joint_position,
                    max_effort,
                );
            }
            return (GoalEndStatus::Canceled, r);
        }
        if p.command_seq < seq {
            continue; // not applied yet
        }
        let t = p.snapshot.time;
        let v = p.snapshot.joint_velocity[j0];
        if last_move.is_none() || v.abs() > g.stall_velocity_threshold {
            last_move = Some(t);
        }
        r.reached_goal = (target - r.position).abs() < g.goal_tolerance;
        r.stalled = !r.reached_goal && t - last_move.unwrap_or(t) > g.stall_timeout;
        if t - last_feedback >= monitor_period || r.reached_goal || r.stalled {
            last_feedback = t;
            let fb = GripperCommandFeedback {
                position: r.position,
                effort: r.effort,
                stalled: r.stalled,
                reached_goal: r.reached_goal,
            };
            if let Err(e) = server.publish_feedback(handle, fb).await {
                log::debug!("gripper feedback: {e:?}");
            }
        }
        if r.reached_goal {
            return (GoalEndStatus::Succeeded, r);
        }
        if r.stalled {
            let status = if g.allow_stalling {
                GoalEndStatus::Succeeded
            } else {
                GoalEndStatus::Aborted
            };
            return (status, r);
        }
    }
}

/// Serve FollowJointTrajectory goals. A new goal (or any newer command)
/// preempts the executing one, which ends canceled.
pub async fn run_trajectory_server(server: TrajectoryServer, s: Arc<Shared>) {
    let server = Arc::new(server);
    let cancels = Arc::new(Cancels::default());
    let label = TRAJECTORY_ACTION;
    cancel_task!(server, cancels, label);
    loop {
        let new_goal = match server.receive_new_goal().await {
            Ok(h) => h,
            Err(e) => {
                log::warn!("{label}: bad goal request: {e:?}");
                continue;
            }
        };
        let Some(goal) = server.get_new_goal(new_goal.clone()) else {
            continue;
        };
        let traj = match trajectory_from(&s, &goal.trajectory) {
            Ok(t) => t,
            Err(r) => {
                s.reject(label, &r);
                let _ = server.reject_goal(new_goal).await;
                continue;
            }
        };
        let Ok(accepted) = server.accept_goal(new_goal).await else {
            continue;
        };
        let Ok(executing) = server.start_executing_goal(accepted).await else {
            continue;
        };
        let cancel = cancels.register(executing.goal_id());
        let (server, s, cancels) = (server.clone(), s.clone(), cancels.clone());
        tokio::spawn(async move {
            let id = executing.goal_id();
            let (status, result) =
                execute_trajectory(&server, &s, executing.clone(), &goal, traj, &cancel).await;
            cancels.remove(&id);
            finish(&server, executing, status, result, label).await;
        });
    }
}

fn fjt_result(code: i32, text: impl Into<String>) -> FollowJointTrajectoryResult {
    FollowJointTrajectoryResult {
        error_code: code,
        error_string: text.into(),
    }
}

async fn execute_trajectory(
    server: &TrajectoryServer,
    s: &Shared,
    handle: ExecutingGoalHandle<FollowJointTrajectoryGoal>,
    goal: &FollowJointTrajectoryGoal,
    traj: super::trajectory::Trajectory,
    cancel: &AtomicBool,
) -> (GoalEndStatus, FollowJointTrajectoryResult) {
    let cfg = &s.cfg.trajectory;
    let joints = traj.joints.clone();
    let final_q = traj.points.last().expect("validated").positions.clone();
    // goal tolerances: > 0 given, 0 the default, < 0 not checked
    let tol: Vec<Option<f64>> = goal
        .trajectory
        .joint_names
        .iter()
        .map(
            |n| match goal.goal_tolerance.iter().find(|t| &t.name == n) {
                Some(t) if t.position > 0.0 => Some(t.position),
                Some(t) if t.position < 0.0 => None,
                _ => Some(cfg.goal_tolerance),
            },
        )
        .collect();
    let gtt = goal.goal_time_tolerance.to_nanos() as f64 * 1e-9;
    let goal_time_tolerance = if gtt > 0.0 {
        gtt
    } else {
        cfg.goal_time_tolerance
    };
    let seq = s.next_seq();
    let start_ns = {
        let ns = goal.trajectory.header.stamp.to_nanos();
        (ns != 0).then_some(ns)
    };
    let mut rx = s.latest.clone();
    if s.offer(
        TRAJECTORY_ACTION,
        PhysicsInput::Trajectory {
            seq,
            trajectory: traj,
            start_ns,
        },
    )
    .is_err()
    {
        return (
            GoalEndStatus::Aborted,
            fjt_result(
                FollowJointTrajectoryResult::INVALID_GOAL,
                "command queue full",
            ),
        );
    }
    let names = goal.trajectory.joint_names.clone();
    let mut finished_at: Option<f64> = None;
    let monitor_period = 1.0 / s.cfg.gripper.action_monitor_rate;
    let mut last_feedback = f64::NEG_INFINITY;
    loop {
        let Some(p) = next_snapshot(&mut rx).await else {
            return (
                GoalEndStatus::Aborted,
                fjt_result(-1, "no state from the physics thread"),
            );
        };
        if p.command_seq < seq {
            continue;
        }
        let snap = &p.snapshot;
        if cancel.load(Ordering::Relaxed) {
            hold(s, TRAJECTORY_ACTION, &joints, &snap.joint_position, None);
            return (
                GoalEndStatus::Canceled,
                fjt_result(FollowJointTrajectoryResult::SUCCESSFUL, "canceled"),
            );
        }
        if p.command_seq > seq && p.trajectory_seq != seq {
            return (
                GoalEndStatus::Canceled,
                fjt_result(
                    FollowJointTrajectoryResult::SUCCESSFUL,
                    "preempted by a newer command or goal",
                ),
            );
        }
        let actual: Vec<f64> = joints.iter().map(|&j| snap.joint_position[j]).collect();
        let velocity: Vec<f64> = joints.iter().map(|&j| snap.joint_velocity[j]).collect();
        let desired: Vec<f64> = joints.iter().map(|&j| snap.joint_target[j]).collect();
        if snap.time - last_feedback >= monitor_period {
            last_feedback = snap.time;
            let pt = |positions: Vec<f64>, velocities: Vec<f64>| JointTrajectoryPoint {
                positions,
                velocities,
                ..Default::default()
            };
            let fb = FollowJointTrajectoryFeedback {
                header: super::convert::header(p.stamp_ns, ""),
                joint_names: names.clone(),
                desired: pt(desired.clone(), vec![]),
                actual: pt(actual.clone(), velocity),
                error: pt(
                    desired.iter().zip(&actual).map(|(d, a)| d - a).collect(),
                    vec![],
                ),
                ..Default::default()
            };
            if let Err(e) = server.publish_feedback(handle.clone(), fb).await {
                log::debug!("trajectory feedback: {e:?}");
            }
        }
        if p.trajectory_seq == seq {
            continue; // still following
        }
        let t_done = *finished_at.get_or_insert(snap.time);
        let worst = actual
            .iter()
            .zip(&final_q)
            .zip(&tol)
            .filter_map(|((a, q), t)| t.map(|t| ((a - q).abs(), t)))
            .find(|(e, t)| e > t);
        match worst {
            None => {
                return (
                    GoalEndStatus::Succeeded,
                    fjt_result(FollowJointTrajectoryResult::SUCCESSFUL, ""),
                )
            }
            Some((e, t)) if snap.time - t_done > goal_time_tolerance => {
                return (
                    GoalEndStatus::Aborted,
                    fjt_result(
                        FollowJointTrajectoryResult::GOAL_TOLERANCE_VIOLATED,
                        format!(
                            "final position error {e:.4} above tolerance {t} after {goal_time_tolerance} s"
                        ),
                    ),
                )
            }
            _ => {}
        }
    }
}
