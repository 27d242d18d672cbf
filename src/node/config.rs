//! `config/node.toml`: what `rheograsp node` serves and how.
//!
//! Every field has a default (the shipped file only restates them) and is
//! checked by [`NodeConfig::validate`]; errors name the file and the field.

use crate::grasp::config::SceneConfig;
use crate::shm::{ShmConfig, ShmError};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Errors reading or checking a node configuration.
#[derive(Debug, thiserror::Error)]
pub enum NodeConfigError {
    /// The file could not be read.
    #[error("cannot read node config {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The TOML is malformed or has unknown/mistyped fields.
    #[error("node config {path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the TOML parser said (line, column, field).
        message: String,
    },
    /// A field has a value outside its range.
    #[error("node config {path}: field `{field}`: {message}")]
    Invalid {
        /// The file (`<default>` for the built-in defaults).
        path: PathBuf,
        /// Dotted field name, e.g. `clock.physics_rate`.
        field: &'static str,
        /// What was expected.
        message: String,
    },
}

/// How the physics thread is paced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ClockMode {
    /// Paced to the wall clock: one step every `1/physics_rate` s; stamps
    /// are wall-clock (ROS) time.
    Realtime,
    /// As fast as possible; `/clock` is published and every stamp is
    /// simulation time (subscribers set `use_sim_time`).
    Lockstep,
}

/// Which request/reply mapping the services and actions use on DDS.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ServiceMappingChoice {
    /// rmw_cyclonedds_cpp: a 16-byte request header in the payload.
    Cyclone,
    /// rmw_fastrtps_cpp (the ROS 2 Jazzy default RMW): the request id in
    /// the RTPS inline QoS (RPC over DDS "enhanced").
    Enhanced,
}

/// The whole file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeConfig {
    /// ROS graph settings.
    pub ros: RosSection,
    /// Pacing and publish rates.
    pub clock: ClockSection,
    /// Capacities of the channels between the DDS side and the physics.
    pub channels: ChannelSection,
    /// GripperCommand action server.
    pub gripper: GripperSection,
    /// Trajectory input (topic and FollowJointTrajectory action).
    pub trajectory: TrajectorySection,
    /// What is simulated: the schema of a grasp trial's `[scene]`
    /// ([`SceneConfig`]: hand URDF relative to the config file, base pose,
    /// object, table, friction); its `dt` is replaced by
    /// `1/clock.physics_rate`. Default [`DEFAULT_SCENE_TOML`].
    #[serde(default = "default_scene")]
    pub scene: SceneConfig,
    /// The iceoryx2 shared-memory channel for co-located planners.
    pub shm: ShmSection,
}

/// `[shm]`: iceoryx2 services `<prefix>/state`, `<prefix>/state/event` and
/// `<prefix>/command` (see [`crate::shm`]); every field but `enabled` is a
/// field of [`ShmConfig`] with its documented default.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default)]
pub struct ShmSection {
    /// Open the services (`true`) or not. Default `true`.
    pub enabled: bool,
    /// Names and buffer sizes ([`ShmConfig`]; unknown keys are rejected).
    #[serde(flatten)]
    pub config: ShmConfig,
}

impl Default for ShmSection {
    fn default() -> Self {
        Self {
            enabled: true,
            config: ShmConfig::default(),
        }
    }
}

/// `[ros]`
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RosSection {
    /// ROS namespace of the node; relative topics resolve in it. Absolute,
    /// e.g. `/` or `/left_arm`. Default `/`.
    pub namespace: String,
    /// Prepended to every frame id on `/tf`, `/tf_static` and in message
    /// headers (robot_state_publisher's `frame_prefix`), e.g. `left/`.
    /// Default empty.
    pub frame_prefix: String,
    /// Fixed world frame the object and the hand base live in. Default
    /// `world`.
    pub world_frame: String,
    /// DDS mapping of services and actions (`cyclone` or `enhanced`); set
    /// it to the RMW of the ROS 2 peers. Default `cyclone`.
    pub service_mapping: ServiceMappingChoice,
}

/// `[clock]`
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClockSection {
    /// `realtime` or `lockstep`. Default `realtime`.
    pub mode: ClockMode,
    /// Physics steps per simulated second (Hz, 1 to 100000); the step is
    /// `1/physics_rate`. Default 1000.
    pub physics_rate: f64,
    /// Rate of `/joint_states`, `/tf`, contact and support wrenches, and
    /// `/clock` in lockstep (Hz of simulated time, > 0, at most
    /// `physics_rate`). Default 100.
    pub publish_rate: f64,
    /// Rate of the heavier `/rheograsp/mesh` and `/rheograsp/nodes` (Hz,
    /// > 0, at most `publish_rate`). Default 10.
    pub mesh_rate: f64,
    /// Rate of `/diagnostics` (Hz of wall time, 0.1 to 100). Default 1
    /// (diagnostic_updater's rate).
    pub diagnostics_rate: f64,
}

/// `[channels]`
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChannelSection {
    /// Commands queued for the physics thread (1 to 65536). When full, new
    /// commands are dropped and counted; the physics drains the queue every
    /// step. Default 256.
    pub command_capacity: usize,
    /// Snapshots queued for publishing (1 to 1024). In real time a full
    /// queue drops the snapshot (counted) instead of blocking the physics;
    /// in lockstep the physics waits. Default 8.
    pub snapshot_capacity: usize,
}

/// `[gripper]`: as ros2_controllers' gripper_action_controller.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GripperSection {
    /// Joints the GripperCommand position is sent to (each gets the same
    /// target; feedback reports the first). Actuated joints only (a mimic
    /// joint follows its leader). Default `["left_finger_joint"]` (the
    /// parallel gripper's right finger mimics the left).
    pub joints: Vec<String>,
    /// Position error under which the goal is reached (m or rad, > 0).
    /// Default 0.001 (gripper_action_controller's 0.01 is 40 % of this
    /// gripper's stroke).
    pub goal_tolerance: f64,
    /// Speed under which the gripper counts as not moving (m/s or rad/s,
    /// > 0). Default 0.001.
    pub stall_velocity_threshold: f64,
    /// Time without movement after which it has stalled (s, > 0).
    /// Default 1.0.
    pub stall_timeout: f64,
    /// A stall ends the goal as succeeded (`true`) or aborted (`false`);
    /// `stalled` is set in the result either way. Default `false`.
    pub allow_stalling: bool,
    /// Feedback rate (Hz of simulated time, > 0). Default 20.
    pub action_monitor_rate: f64,
}

/// `[trajectory]`: as ros2_controllers' joint_trajectory_controller.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrajectorySection {
    /// Final-position tolerance of every joint when the goal gives none
    /// (m or rad, > 0). Default 0.01.
    pub goal_tolerance: f64,
    /// Extra time after the last point to reach it when the goal gives
    /// none (s, ≥ 0). Default 0.5.
    pub goal_time_tolerance: f64,
    /// Longest accepted trajectory (s, > 0). Default 3600.
    pub max_duration: f64,
    /// Most points accepted in one trajectory (≥ 1). Default 100000.
    pub max_points: usize,
}

/// The default `[scene]`: the parallel gripper of `urdf/` (fingers pointing
/// down, closing along world y) over a 40 mm disc of sweets material 1
/// (dual moduli), 2D, 12 mm thick, lying on a table at z = 0 in the
/// fingers' closing plane x = 0; dynamic hand (effort-limited servos, so a
/// GripperCommand's `max_effort` bounds the squeeze). The same text is the
/// `[scene]` of `config/node.toml` (checked by tests/node_units.rs).
pub const DEFAULT_SCENE_TOML: &str = r#"
hand = "../urdf/parallel_gripper.urdf"
base_xyz = [0.0, 0.0, 0.13]
base_rpy = [3.141592653589793, 0.0, 0.0]
mode = "dynamic"
dt = 0.001
initial_joints = { left_finger_joint = 0.025 }

[object]
dimension = 2
shape = "disc"
radius = 0.02
material = "sweets-1-dual"
density = 1250.0
thickness = 0.012
plane = { point = [0.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0], u = [0.0, 1.0, 0.0] }

[table]
top = 0.0
"#;

fn default_scene() -> SceneConfig {
    toml::from_str(DEFAULT_SCENE_TOML).expect("DEFAULT_SCENE_TOML is a valid [scene]")
}

impl Default for NodeConfig {
    fn default() -> Self {
        Self {
            ros: RosSection::default(),
            clock: ClockSection::default(),
            channels: ChannelSection::default(),
            gripper: GripperSection::default(),
            trajectory: TrajectorySection::default(),
            scene: default_scene(),
            shm: ShmSection::default(),
        }
    }
}

impl Default for RosSection {
    fn default() -> Self {
        Self {
            namespace: "/".into(),
            frame_prefix: String::new(),
            world_frame: "world".into(),
            service_mapping: ServiceMappingChoice::Cyclone,
        }
    }
}

impl Default for ClockSection {
    fn default() -> Self {
        Self {
            mode: ClockMode::Realtime,
            physics_rate: 1000.0,
            publish_rate: 100.0,
            mesh_rate: 10.0,
            diagnostics_rate: 1.0,
        }
    }
}

impl Default for ChannelSection {
    fn default() -> Self {
        Self {
            command_capacity: 256,
            snapshot_capacity: 8,
        }
    }
}

impl Default for GripperSection {
    fn default() -> Self {
        Self {
            joints: vec!["left_finger_joint".into()],
            goal_tolerance: 0.001,
            stall_velocity_threshold: 0.001,
            stall_timeout: 1.0,
            allow_stalling: false,
            action_monitor_rate: 20.0,
        }
    }
}

impl Default for TrajectorySection {
    fn default() -> Self {
        Self {
            goal_tolerance: 0.01,
            goal_time_tolerance: 0.5,
            max_duration: 3600.0,
            max_points: 100_000,
        }
    }
}

fn finite_in(v: f64, lo: f64, hi: f64) -> bool {
    v.is_finite() && v >= lo && v <= hi
}

impl NodeConfig {
    /// Read and validate a file.
    pub fn load(path: &Path) -> Result<Self, NodeConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| NodeConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path)
    }

    /// Parse and validate TOML text; `path` is only used in messages.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, NodeConfigError> {
        let cfg: NodeConfig = toml::from_str(text).map_err(|e| NodeConfigError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        cfg.validate(path)?;
        Ok(cfg)
    }

    /// Physics step (s).
    pub fn step(&self) -> f64 {
        1.0 / self.clock.physics_rate
    }

    /// Check every field's range; `path` names the file in the error.
    pub fn validate(&self, path: &Path) -> Result<(), NodeConfigError> {
        let bad = |field: &'static str, message: String| NodeConfigError::Invalid {
            path: path.to_path_buf(),
            field,
            message,
        };
        let ns = &self.ros.namespace;
        if !ns.starts_with('/')
            || (ns.len() > 1 && ns.ends_with('/'))
            || ns.contains("//")
            || !ns
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
            || ns
                .split('/')
                .any(|tok| tok.starts_with(|c: char| c.is_ascii_digit()))
        {
            return Err(bad(
                "ros.namespace",
                format!(
                    "expected an absolute ROS namespace such as \"/\" or \"/left_arm\" \
                     (letters, digits, '_', tokens not starting with a digit), got {ns:?}"
                ),
            ));
        }
        let frame_ok = |s: &str| {
            s.chars()
                .all(|c| c.is_ascii_alphanumeric() || "_/-.".contains(c))
        };
        if !frame_ok(&self.ros.frame_prefix) {
            return Err(bad(
                "ros.frame_prefix",
                format!(
                    "expected letters, digits, '_', '-', '.', '/', got {:?}",
                    self.ros.frame_prefix
                ),
            ));
        }
        if self.ros.world_frame.is_empty() || !frame_ok(&self.ros.world_frame) {
            return Err(bad(
                "ros.world_frame",
                format!(
                    "expected a non-empty frame id, got {:?}",
                    self.ros.world_frame
                ),
            ));
        }
        let c = &self.clock;
        if !finite_in(c.physics_rate, 1.0, 100_000.0) {
            return Err(bad(
                "clock.physics_rate",
                format!("expected 1 to 100000 Hz, got {}", c.physics_rate),
            ));
        }
        if !(c.publish_rate.is_finite() && c.publish_rate > 0.0 && c.publish_rate <= c.physics_rate)
        {
            return Err(bad(
                "clock.publish_rate",
                format!(
                    "expected > 0 Hz and at most clock.physics_rate ({} Hz), got {}",
                    c.physics_rate, c.publish_rate
                ),
            ));
        }
        if !(c.mesh_rate.is_finite() && c.mesh_rate > 0.0 && c.mesh_rate <= c.publish_rate) {
            return Err(bad(
                "clock.mesh_rate",
                format!(
                    "expected > 0 Hz and at most clock.publish_rate ({} Hz), got {}",
                    c.publish_rate, c.mesh_rate
                ),
            ));
        }
        if !finite_in(c.diagnostics_rate, 0.1, 100.0) {
            return Err(bad(
                "clock.diagnostics_rate",
                format!("expected 0.1 to 100 Hz, got {}", c.diagnostics_rate),
            ));
        }
        if !(1..=65536).contains(&self.channels.command_capacity) {
            return Err(bad(
                "channels.command_capacity",
                format!(
                    "expected 1 to 65536, got {}",
                    self.channels.command_capacity
                ),
            ));
        }
        if !(1..=1024).contains(&self.channels.snapshot_capacity) {
            return Err(bad(
                "channels.snapshot_capacity",
                format!(
                    "expected 1 to 1024, got {}",
                    self.channels.snapshot_capacity
                ),
            ));
        }
        let g = &self.gripper;
        if g.joints.is_empty() || g.joints.iter().any(|j| j.is_empty()) {
            return Err(bad(
                "gripper.joints",
                "expected at least one non-empty joint name".into(),
            ));
        }
        for (field, v) in [
            ("gripper.goal_tolerance", g.goal_tolerance),
            (
                "gripper.stall_velocity_threshold",
                g.stall_velocity_threshold,
            ),
            ("gripper.stall_timeout", g.stall_timeout),
            ("gripper.action_monitor_rate", g.action_monitor_rate),
            ("trajectory.goal_tolerance", self.trajectory.goal_tolerance),
            ("trajectory.max_duration", self.trajectory.max_duration),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(field, format!("expected a finite value > 0, got {v}")));
            }
        }
        let t = &self.trajectory;
        if !(t.goal_time_tolerance.is_finite() && t.goal_time_tolerance >= 0.0) {
            return Err(bad(
                "trajectory.goal_time_tolerance",
                format!(
                    "expected a finite value ≥ 0 s, got {}",
                    t.goal_time_tolerance
                ),
            ));
        }
        if t.max_points == 0 {
            return Err(bad("trajectory.max_points", "expected ≥ 1, got 0".into()));
        }
        if let Err(e) = self.shm.config.validate() {
            return Err(match e {
                ShmError::Config { field, expected } => bad(shm_field(field), expected),
                other => bad("shm", other.to_string()),
            });
        }
        Ok(())
    }
}

/// `shm.<field>` as a static name.
fn shm_field(field: &'static str) -> &'static str {
    match field {
        "prefix" => "shm.prefix",
        "node_name" => "shm.node_name",
        "state_buffer" => "shm.state_buffer",
        "state_history" => "shm.state_history",
        "state_subscribers" => "shm.state_subscribers",
        "event_listeners" => "shm.event_listeners",
        "command_buffer" => "shm.command_buffer",
        "command_publishers" => "shm.command_publishers",
        _ => "shm",
    }
}
