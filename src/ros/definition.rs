//! Message definition text as rosbag2 stores it in MCAP schemas
//! (`encoding: ros2msg`).
//!
//! rosbag2 (`LocalMessageDefinitionSource::get_full_text`, Jazzy) writes the
//! root type's `.msg` file verbatim and then, depth first, each dependency
//! not yet written, as
//!
//! ```text
//! <root .msg text>
//! ================================================================================
//! MSG: std_msgs/Header
//! <Header.msg text>
//! ================================================================================
//! MSG: builtin_interfaces/Time
//! <Time.msg text>
//! ```
//!
//! where the dependencies of one file are the non-primitive field types at the
//! start of its lines, as written (`Point` in geometry_msgs becomes
//! `geometry_msgs/Point`), in sorted order. This module reproduces that
//! algorithm over the verbatim Jazzy files embedded from `msg/defs/`
//! (their origin and commits: `msg/defs/SOURCES.md`).

use std::collections::{BTreeSet, HashSet};

/// Verbatim interface files of ROS 2 Jazzy, keyed `pkg/kind/Name`.
const FILES: &[(&str, &str)] = &[
    (
        "action_msgs/msg/GoalInfo",
        include_str!("msg/defs/action_msgs/msg/GoalInfo.msg"),
    ),
    (
        "action_msgs/msg/GoalStatus",
        include_str!("msg/defs/action_msgs/msg/GoalStatus.msg"),
    ),
    (
        "action_msgs/msg/GoalStatusArray",
        include_str!("msg/defs/action_msgs/msg/GoalStatusArray.msg"),
    ),
    (
        "builtin_interfaces/msg/Duration",
        include_str!("msg/defs/builtin_interfaces/msg/Duration.msg"),
    ),
    (
        "builtin_interfaces/msg/Time",
        include_str!("msg/defs/builtin_interfaces/msg/Time.msg"),
    ),
    (
        "control_msgs/action/FollowJointTrajectory",
        include_str!("msg/defs/control_msgs/action/FollowJointTrajectory.action"),
    ),
    (
        "control_msgs/action/GripperCommand",
        include_str!("msg/defs/control_msgs/action/GripperCommand.action"),
    ),
    (
        "control_msgs/msg/GripperCommand",
        include_str!("msg/defs/control_msgs/msg/GripperCommand.msg"),
    ),
    (
        "control_msgs/msg/JointComponentTolerance",
        include_str!("msg/defs/control_msgs/msg/JointComponentTolerance.msg"),
    ),
    (
        "control_msgs/msg/JointTolerance",
        include_str!("msg/defs/control_msgs/msg/JointTolerance.msg"),
    ),
    (
        "diagnostic_msgs/msg/DiagnosticArray",
        include_str!("msg/defs/diagnostic_msgs/msg/DiagnosticArray.msg"),
    ),
    (
        "diagnostic_msgs/msg/DiagnosticStatus",
        include_str!("msg/defs/diagnostic_msgs/msg/DiagnosticStatus.msg"),
    ),
    (
        "diagnostic_msgs/msg/KeyValue",
        include_str!("msg/defs/diagnostic_msgs/msg/KeyValue.msg"),
    ),
    (
        "geometry_msgs/msg/Point",
        include_str!("msg/defs/geometry_msgs/msg/Point.msg"),
    ),
    (
        "geometry_msgs/msg/Pose",
        include_str!("msg/defs/geometry_msgs/msg/Pose.msg"),
    ),
    (
        "geometry_msgs/msg/Quaternion",
        include_str!("msg/defs/geometry_msgs/msg/Quaternion.msg"),
    ),
    (
        "geometry_msgs/msg/Transform",
        include_str!("msg/defs/geometry_msgs/msg/Transform.msg"),
    ),
    (
        "geometry_msgs/msg/TransformStamped",
        include_str!("msg/defs/geometry_msgs/msg/TransformStamped.msg"),
    ),
    (
        "geometry_msgs/msg/Twist",
        include_str!("msg/defs/geometry_msgs/msg/Twist.msg"),
    ),
    (
        "geometry_msgs/msg/Vector3",
        include_str!("msg/defs/geometry_msgs/msg/Vector3.msg"),
    ),
    (
        "geometry_msgs/msg/Wrench",
        include_str!("msg/defs/geometry_msgs/msg/Wrench.msg"),
    ),
    (
        "geometry_msgs/msg/WrenchStamped",
        include_str!("msg/defs/geometry_msgs/msg/WrenchStamped.msg"),
    ),
    (
        "rosgraph_msgs/msg/Clock",
        include_str!("msg/defs/rosgraph_msgs/msg/Clock.msg"),
    ),
    (
        "sensor_msgs/msg/CompressedImage",
        include_str!("msg/defs/sensor_msgs/msg/CompressedImage.msg"),
    ),
    (
        "sensor_msgs/msg/JointState",
        include_str!("msg/defs/sensor_msgs/msg/JointState.msg"),
    ),
    (
        "sensor_msgs/msg/PointCloud2",
        include_str!("msg/defs/sensor_msgs/msg/PointCloud2.msg"),
    ),
    (
        "sensor_msgs/msg/PointField",
        include_str!("msg/defs/sensor_msgs/msg/PointField.msg"),
    ),
    (
        "std_msgs/msg/ColorRGBA",
        include_str!("msg/defs/std_msgs/msg/ColorRGBA.msg"),
    ),
    (
        "std_msgs/msg/Header",
        include_str!("msg/defs/std_msgs/msg/Header.msg"),
    ),
    (
        "std_msgs/msg/String",
        include_str!("msg/defs/std_msgs/msg/String.msg"),
    ),
    (
        "std_srvs/srv/Trigger",
        include_str!("msg/defs/std_srvs/srv/Trigger.srv"),
    ),
    (
        "tf2_msgs/msg/TFMessage",
        include_str!("msg/defs/tf2_msgs/msg/TFMessage.msg"),
    ),
    (
        "trajectory_msgs/msg/JointTrajectory",
        include_str!("msg/defs/trajectory_msgs/msg/JointTrajectory.msg"),
    ),
    (
        "trajectory_msgs/msg/JointTrajectoryPoint",
        include_str!("msg/defs/trajectory_msgs/msg/JointTrajectoryPoint.msg"),
    ),
    (
        "trajectory_msgs/msg/MultiDOFJointTrajectory",
        include_str!("msg/defs/trajectory_msgs/msg/MultiDOFJointTrajectory.msg"),
    ),
    (
        "trajectory_msgs/msg/MultiDOFJointTrajectoryPoint",
        include_str!("msg/defs/trajectory_msgs/msg/MultiDOFJointTrajectoryPoint.msg"),
    ),
    (
        "unique_identifier_msgs/msg/UUID",
        include_str!("msg/defs/unique_identifier_msgs/msg/UUID.msg"),
    ),
    (
        "visualization_msgs/msg/Marker",
        include_str!("msg/defs/visualization_msgs/msg/Marker.msg"),
    ),
    (
        "visualization_msgs/msg/MeshFile",
        include_str!("msg/defs/visualization_msgs/msg/MeshFile.msg"),
    ),
    (
        "visualization_msgs/msg/UVCoordinate",
        include_str!("msg/defs/visualization_msgs/msg/UVCoordinate.msg"),
    ),
];

/// Primitive field types of `.msg` files (rosbag2's list).
const PRIMITIVE_TYPES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// The 80-character delimiter line rosbag2 puts before each dependency.
pub const DELIMITER: &str =
    "================================================================================";

/// The names of every interface type embedded here (`pkg/msg/Name`,
/// `pkg/srv/Name_Request`, `pkg/action/Name_Goal`, ...).
pub fn known_types() -> Vec<String> {
    let mut out = Vec::new();
    for (key, _) in FILES {
        let (pkg, kind, name) = split3(key).expect("FILES keys are pkg/kind/Name");
        match kind {
            "msg" => out.push(key.to_string()),
            "srv" => {
                for part in ["Request", "Response"] {
                    out.push(format!("{pkg}/srv/{name}_{part}"));
                }
            }
            "action" => {
                for part in ["Goal", "Result", "Feedback"] {
                    out.push(format!("{pkg}/action/{name}_{part}"));
                }
            }
            _ => {}
        }
    }
    out
}

fn split3(s: &str) -> Option<(&str, &str, &str)> {
    let mut it = s.split('/');
    let (a, b, c) = (it.next()?, it.next()?, it.next()?);
    if it.next().is_some() {
        return None;
    }
    Some((a, b, c))
}

fn file(key: &str) -> Option<&'static str> {
    FILES.iter().find(|(k, _)| *k == key).map(|(_, t)| *t)
}

/// Splits a `.srv` or `.action` file at its `---` lines.
fn sections(text: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut start = 0;
    let mut pos = 0;
    for line in text.split_inclusive('\n') {
        if line.trim_end() == "---" {
            out.push(&text[start..pos]);
            start = pos + line.len();
        }
        pos += line.len();
    }
    out.push(&text[start..]);
    out
}

/// The own text (no dependencies) of one interface type, given as
/// `pkg/Name` or `pkg/msg/Name` (messages), `pkg/srv/Name_Request` /
/// `_Response` (service parts), `pkg/action/Name_Goal` / `_Result` /
/// `_Feedback` (action parts). `None` for a type not embedded here.
pub fn definition_text(type_name: &str) -> Option<&'static str> {
    let parts: Vec<&str> = type_name.split('/').collect();
    match parts.as_slice() {
        [pkg, name] => file(&format!("{pkg}/msg/{name}")),
        [pkg, "msg", name] => file(&format!("{pkg}/msg/{name}")),
        [pkg, kind @ ("srv" | "action"), name] => {
            let (base, part) = name.rsplit_once('_')?;
            let index = match (*kind, part) {
                ("srv", "Request") | ("action", "Goal") => 0,
                ("srv", "Response") | ("action", "Result") => 1,
                ("action", "Feedback") => 2,
                _ => return None,
            };
            let text = file(&format!("{pkg}/{kind}/{base}"))?;
            sections(text).get(index).copied()
        }
        _ => None,
    }
}

/// The dependencies of one definition text as rosbag2 finds them: at the
/// start of each line (after white space) a field type `[A-Za-z0-9_/]+`,
/// optionally followed by `[...]`, then white space; primitive types are
/// skipped and a type without a package gets `package_context/`.
pub fn dependencies(text: &str, package_context: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in text.lines() {
        let line = line.trim_start();
        let end = line
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '/'))
            .unwrap_or(line.len());
        if end == 0 {
            continue;
        }
        let ty = &line[..end];
        let mut rest = &line[end..];
        if rest.starts_with('[') {
            match rest.find(']') {
                Some(close) => rest = &rest[close + 1..],
                None => continue,
            }
        }
        if !rest.starts_with(|c: char| c.is_whitespace()) {
            continue;
        }
        if PRIMITIVE_TYPES.contains(&ty) {
            continue;
        }
        if ty.contains('/') {
            out.insert(ty.to_string());
        } else {
            out.insert(format!("{package_context}/{ty}"));
        }
    }
    out
}

/// The full `ros2msg` schema text of a type as rosbag2 writes it into MCAP:
/// its own text, then every dependency (depth first, sorted per file, each
/// once) behind a [`DELIMITER`] line and `MSG: pkg/Name`. `None` if the type
/// or one of its dependencies is not embedded here.
pub fn definition(type_name: &str) -> Option<String> {
    let root_text = definition_text(type_name)?;
    let package = type_name.split('/').next()?;
    let mut seen = HashSet::new();
    append(root_text, package, &mut seen, 32)
}

fn append(text: &str, package: &str, seen: &mut HashSet<String>, depth: u32) -> Option<String> {
    if depth == 0 {
        return None;
    }
    let mut result = text.to_string();
    for dep in dependencies(text, package) {
        if seen.insert(dep.clone()) {
            let dep_text = definition_text(&dep)?;
            let dep_package = dep.split('/').next()?;
            result.push('\n');
            result.push_str(DELIMITER);
            result.push_str("\nMSG: ");
            result.push_str(&dep);
            result.push('\n');
            result.push_str(&append(dep_text, dep_package, seen, depth - 1)?);
        }
    }
    Some(result)
}
