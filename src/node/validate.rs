//! Checking incoming commands before they reach the physics thread.
//!
//! A bad message is rejected whole (nothing of it is applied), logged with
//! the topic and the reason, and counted by [`RejectKind`] in
//! `/diagnostics`; the node carries on.

use super::sim::{JointCommand, JointTarget};
use super::trajectory::{Trajectory, TrajectoryPoint};
use std::collections::HashSet;

/// Counted kinds of rejection (the keys in `/diagnostics`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RejectKind {
    /// A joint name the simulation does not have.
    UnknownJoint,
    /// NaN or infinite value.
    NonFinite,
    /// Arrays of different lengths.
    LengthMismatch,
    /// A joint named twice.
    DuplicateJoint,
    /// No joints, no points.
    Empty,
    /// Effort limit ≤ 0 or infinite.
    BadEffort,
    /// Trajectory times not increasing, negative or too long.
    BadTiming,
    /// Refused by the simulation.
    Simulation,
    /// Command queue to the physics thread full.
    QueueFull,
    /// Payload that could not be decoded.
    Undecodable,
}

impl RejectKind {
    /// All kinds, in the order of `/diagnostics`.
    pub const ALL: [RejectKind; 10] = [
        RejectKind::UnknownJoint,
        RejectKind::NonFinite,
        RejectKind::LengthMismatch,
        RejectKind::DuplicateJoint,
        RejectKind::Empty,
        RejectKind::BadEffort,
        RejectKind::BadTiming,
        RejectKind::Simulation,
        RejectKind::QueueFull,
        RejectKind::Undecodable,
    ];

    /// Key used in `/diagnostics`.
    pub fn key(self) -> &'static str {
        match self {
            RejectKind::UnknownJoint => "rejected unknown joint",
            RejectKind::NonFinite => "rejected non-finite value",
            RejectKind::LengthMismatch => "rejected array length mismatch",
            RejectKind::DuplicateJoint => "rejected duplicate joint",
            RejectKind::Empty => "rejected empty command",
            RejectKind::BadEffort => "rejected bad effort limit",
            RejectKind::BadTiming => "rejected bad trajectory timing",
            RejectKind::Simulation => "rejected by simulation",
            RejectKind::QueueFull => "dropped command queue full",
            RejectKind::Undecodable => "rejected undecodable message",
        }
    }

    /// Index into [`RejectKind::ALL`].
    pub fn index(self) -> usize {
        RejectKind::ALL.iter().position(|k| *k == self).unwrap_or(0)
    }
}

/// A rejected command: kind and a message naming the joint or field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct Rejection {
    /// Counted kind.
    pub kind: RejectKind,
    /// What was wrong.
    pub message: String,
}

fn reject(kind: RejectKind, message: String) -> Rejection {
    Rejection { kind, message }
}

fn resolve_names(known: &[String], names: &[String]) -> Result<Vec<usize>, Rejection> {
    if names.is_empty() {
        return Err(reject(RejectKind::Empty, "no joint names".into()));
    }
    let mut seen = HashSet::new();
    names
        .iter()
        .map(|n| {
            let i = known.iter().position(|k| k == n).ok_or_else(|| {
                reject(
                    RejectKind::UnknownJoint,
                    format!("unknown joint {n:?} (known: {})", known.join(", ")),
                )
            })?;
            if !seen.insert(i) {
                return Err(reject(
                    RejectKind::DuplicateJoint,
                    format!("joint {n:?} named twice"),
                ));
            }
            Ok(i)
        })
        .collect()
}

fn check_len(field: &str, len: usize, n: usize, optional: bool) -> Result<(), Rejection> {
    if len == n || (optional && len == 0) {
        Ok(())
    } else {
        Err(reject(
            RejectKind::LengthMismatch,
            format!(
                "{field} has {len} entries for {n} joint names{}",
                if optional {
                    " (expected 0 or one per name)"
                } else {
                    ""
                }
            ),
        ))
    }
}

/// A `sensor_msgs/JointState` used as a command: `position` is the target
/// of each named joint (required, one per name), `effort` if filled the
/// effort limit (> 0; NaN = the URDF limit), `velocity` is ignored but must
/// have 0 or one entry per name.
pub fn joint_command_from_state(
    known: &[String],
    name: &[String],
    position: &[f64],
    velocity: &[f64],
    effort: &[f64],
) -> Result<JointCommand, Rejection> {
    let idx = resolve_names(known, name)?;
    let n = name.len();
    check_len("position", position.len(), n, false)?;
    check_len("velocity", velocity.len(), n, true)?;
    check_len("effort", effort.len(), n, true)?;
    let mut targets = Vec::with_capacity(n);
    for (k, &joint) in idx.iter().enumerate() {
        let p = position[k];
        if !p.is_finite() {
            return Err(reject(
                RejectKind::NonFinite,
                format!("position of joint {:?} is {p}", name[k]),
            ));
        }
        if let Some(&v) = velocity.get(k) {
            if v.is_infinite() {
                return Err(reject(
                    RejectKind::NonFinite,
                    format!("velocity of joint {:?} is {v}", name[k]),
                ));
            }
        }
        let max_effort = match effort.get(k) {
            None => None,
            Some(e) if e.is_nan() => None,
            Some(&e) if e.is_finite() && e > 0.0 => Some(e),
            Some(&e) => {
                return Err(reject(
                    RejectKind::BadEffort,
                    format!(
                    "effort limit of joint {:?} is {e} (expected > 0, or NaN for the URDF limit)",
                    name[k]
                ),
                ))
            }
        };
        targets.push(JointTarget {
            joint,
            position: p,
            max_effort,
        });
    }
    Ok(JointCommand { targets })
}

/// One point of a `trajectory_msgs/JointTrajectory` as received.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct RawPoint<'a> {
    /// Positions (one per joint name).
    pub positions: &'a [f64],
    /// Velocities (0 or one per joint name).
    pub velocities: &'a [f64],
    /// Accelerations (0 or one per joint name; only checked).
    pub accelerations: &'a [f64],
    /// Efforts (0 or one per joint name; only checked).
    pub effort: &'a [f64],
    /// `time_from_start` (s).
    pub time_from_start: f64,
}

/// Limits for [`trajectory_from_msg`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectoryLimits {
    /// Longest accepted `time_from_start` (s).
    pub max_duration: f64,
    /// Most points.
    pub max_points: usize,
}

/// A `trajectory_msgs/JointTrajectory`: names must be known, each point
/// must have one position per name, optional arrays 0 or one per name,
/// everything finite, `time_from_start` ≥ 0 and strictly increasing.
pub fn trajectory_from_msg(
    known: &[String],
    joint_names: &[String],
    points: &[RawPoint<'_>],
    limits: TrajectoryLimits,
) -> Result<Trajectory, Rejection> {
    let joints = resolve_names(known, joint_names)?;
    if points.is_empty() {
        return Err(reject(RejectKind::Empty, "trajectory has no points".into()));
    }
    if points.len() > limits.max_points {
        return Err(reject(
            RejectKind::BadTiming,
            format!(
                "trajectory has {} points (at most {})",
                points.len(),
                limits.max_points
            ),
        ));
    }
    let n = joint_names.len();
    let mut out = Vec::with_capacity(points.len());
    let mut t_prev = f64::NEG_INFINITY;
    for (i, p) in points.iter().enumerate() {
        let field = |f: &str| format!("points[{i}].{f}");
        check_len(&field("positions"), p.positions.len(), n, false)?;
        check_len(&field("velocities"), p.velocities.len(), n, true)?;
        check_len(&field("accelerations"), p.accelerations.len(), n, true)?;
        check_len(&field("effort"), p.effort.len(), n, true)?;
        for (f, arr) in [
            ("positions", p.positions),
            ("velocities", p.velocities),
            ("accelerations", p.accelerations),
            ("effort", p.effort),
        ] {
            if let Some(k) = arr.iter().position(|v| !v.is_finite()) {
                return Err(reject(
                    RejectKind::NonFinite,
                    format!("{} of joint {:?} is {}", field(f), joint_names[k], arr[k]),
                ));
            }
        }
        let t = p.time_from_start;
        if !t.is_finite() || t < 0.0 || t <= t_prev || t > limits.max_duration {
            return Err(reject(
                RejectKind::BadTiming,
                format!(
                    "{} = {t} s (expected ≥ 0, increasing, at most {} s)",
                    field("time_from_start"),
                    limits.max_duration
                ),
            ));
        }
        t_prev = t;
        out.push(TrajectoryPoint {
            time: t,
            positions: p.positions.to_vec(),
            velocities: (!p.velocities.is_empty()).then(|| p.velocities.to_vec()),
        });
    }
    Ok(Trajectory {
        joints,
        points: out,
    })
}
