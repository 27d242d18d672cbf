//! ROS 2 bags: written with `BagWriter` / `BagRecorder`, read back with the
//! `mcap` crate here and, in CI, with the PyPI `rosbags` package
//! (tests/python/read_bag.py), which parses the stored definitions itself.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use rheograsp::ros::bag::{BagCompression, BagError, BagOptions, BagWriter, Qos};
use rheograsp::ros::msg::action_msgs::*;
use rheograsp::ros::msg::builtin_interfaces::{Duration, Time};
use rheograsp::ros::msg::control_msgs::*;
use rheograsp::ros::msg::diagnostic_msgs::*;
use rheograsp::ros::msg::geometry_msgs::*;
use rheograsp::ros::msg::rosgraph_msgs::Clock;
use rheograsp::ros::msg::sensor_msgs::*;
use rheograsp::ros::msg::std_msgs::{self, ColorRGBA, Header};
use rheograsp::ros::msg::std_srvs::*;
use rheograsp::ros::msg::tf2_msgs::TFMessage;
use rheograsp::ros::msg::trajectory_msgs::*;
use rheograsp::ros::msg::unique_identifier_msgs::UUID;
use rheograsp::ros::msg::visualization_msgs::*;
use rheograsp::ros::record::{
    slab_surface, BagRecorder, FramePose, JointSample, LinkWrench, RecorderOptions, SimFrame,
};
use rheograsp::ros::{decode_cdr, RosMessage};
use serde_json::{json, Value};

/// Decodes one stored message to JSON by its schema name, with the Rust
/// types (every type the crate declares).
fn decode_to_json(type_name: &str, data: &[u8]) -> Value {
    fn d<M: RosMessage>(data: &[u8]) -> Value {
        serde_json::to_value(decode_cdr::<M>(data).unwrap()).unwrap()
    }
    match type_name {
        "builtin_interfaces/msg/Time" => d::<Time>(data),
        "builtin_interfaces/msg/Duration" => d::<Duration>(data),
        "std_msgs/msg/Header" => d::<Header>(data),
        "std_msgs/msg/String" => d::<std_msgs::String>(data),
        "std_msgs/msg/ColorRGBA" => d::<ColorRGBA>(data),
        "geometry_msgs/msg/Vector3" => d::<Vector3>(data),
        "geometry_msgs/msg/Point" => d::<Point>(data),
        "geometry_msgs/msg/Quaternion" => d::<Quaternion>(data),
        "geometry_msgs/msg/Pose" => d::<Pose>(data),
        "geometry_msgs/msg/Transform" => d::<Transform>(data),
        "geometry_msgs/msg/TransformStamped" => d::<TransformStamped>(data),
        "geometry_msgs/msg/Wrench" => d::<Wrench>(data),
        "geometry_msgs/msg/WrenchStamped" => d::<WrenchStamped>(data),
        "geometry_msgs/msg/Twist" => d::<Twist>(data),
        "sensor_msgs/msg/JointState" => d::<JointState>(data),
        "sensor_msgs/msg/PointField" => d::<PointField>(data),
        "sensor_msgs/msg/PointCloud2" => d::<PointCloud2>(data),
        "sensor_msgs/msg/CompressedImage" => d::<CompressedImage>(data),
        "trajectory_msgs/msg/JointTrajectory" => d::<JointTrajectory>(data),
        "trajectory_msgs/msg/JointTrajectoryPoint" => d::<JointTrajectoryPoint>(data),
        "trajectory_msgs/msg/MultiDOFJointTrajectory" => d::<MultiDOFJointTrajectory>(data),
        "trajectory_msgs/msg/MultiDOFJointTrajectoryPoint" => {
            d::<MultiDOFJointTrajectoryPoint>(data)
        }
        "tf2_msgs/msg/TFMessage" => d::<TFMessage>(data),
        "rosgraph_msgs/msg/Clock" => d::<Clock>(data),
        "visualization_msgs/msg/Marker" => d::<Marker>(data),
        "visualization_msgs/msg/UVCoordinate" => d::<UVCoordinate>(data),
        "visualization_msgs/msg/MeshFile" => d::<MeshFile>(data),
        "diagnostic_msgs/msg/DiagnosticArray" => d::<DiagnosticArray>(data),
        "diagnostic_msgs/msg/DiagnosticStatus" => d::<DiagnosticStatus>(data),
        "diagnostic_msgs/msg/KeyValue" => d::<KeyValue>(data),
        "control_msgs/msg/GripperCommand" => d::<GripperCommand>(data),
        "control_msgs/msg/JointTolerance" => d::<JointTolerance>(data),
        "control_msgs/msg/JointComponentTolerance" => d::<JointComponentTolerance>(data),
        "control_msgs/action/GripperCommand_Goal" => d::<GripperCommandGoal>(data),
        "control_msgs/action/GripperCommand_Result" => d::<GripperCommandResult>(data),
        "control_msgs/action/GripperCommand_Feedback" => d::<GripperCommandFeedback>(data),
        "control_msgs/action/FollowJointTrajectory_Goal" => d::<FollowJointTrajectoryGoal>(data),
        "control_msgs/action/FollowJointTrajectory_Result" => {
            d::<FollowJointTrajectoryResult>(data)
        }
        "control_msgs/action/FollowJointTrajectory_Feedback" => {
            d::<FollowJointTrajectoryFeedback>(data)
        }
        "std_srvs/srv/Trigger_Request" => d::<TriggerRequest>(data),
        "std_srvs/srv/Trigger_Response" => d::<TriggerResponse>(data),
        "unique_identifier_msgs/msg/UUID" => d::<UUID>(data),
        "action_msgs/msg/GoalInfo" => d::<GoalInfo>(data),
        "action_msgs/msg/GoalStatus" => d::<GoalStatus>(data),
        "action_msgs/msg/GoalStatusArray" => d::<GoalStatusArray>(data),
        other => panic!("no Rust type for {other}"),
    }
}

/// (schema name, schema encoding, schema text, message encoding, channel metadata)
type ChannelInfo = (String, String, String, String, BTreeMap<String, String>);

struct ReadBag {
    profile: String,
    /// (topic, type, stamp, message as JSON) in file order.
    messages: Vec<(String, String, u64, Value)>,
    /// topic -> (schema name, schema encoding, schema text, message encoding, channel metadata)
    channels: BTreeMap<String, ChannelInfo>,
    rosbag2_metadata: BTreeMap<String, String>,
    stats_count: u64,
    chunk_indexes: usize,
}

/// Reads the bag's MCAP file with the mcap crate: the linear record stream
/// (header, metadata) and the indexed summary (channels, statistics).
fn read_bag(dir: &Path) -> ReadBag {
    let name = dir.file_name().unwrap().to_string_lossy();
    let bytes = std::fs::read(dir.join(format!("{name}_0.mcap"))).unwrap();
    let mut profile = String::new();
    let mut rosbag2_metadata = BTreeMap::new();
    for rec in mcap::read::LinearReader::new(&bytes).unwrap() {
        match rec.unwrap() {
            mcap::records::Record::Header(h) => profile = h.profile,
            mcap::records::Record::Metadata(m) if m.name == "rosbag2" => {
                rosbag2_metadata = m.metadata
            }
            _ => {}
        }
    }
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary section");
    let mut channels = BTreeMap::new();
    for c in summary.channels.values() {
        let s = c.schema.as_ref().expect("every channel has a schema");
        channels.insert(
            c.topic.clone(),
            (
                s.name.clone(),
                s.encoding.clone(),
                String::from_utf8(s.data.to_vec()).unwrap(),
                c.message_encoding.clone(),
                c.metadata.clone(),
            ),
        );
    }
    let mut messages = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.log_time, m.publish_time);
        let ty = m.channel.schema.as_ref().unwrap().name.clone();
        let value = decode_to_json(&ty, &m.data);
        messages.push((m.channel.topic.clone(), ty, m.log_time, value));
    }
    ReadBag {
        profile,
        messages,
        channels,
        rosbag2_metadata,
        stats_count: summary.stats.map(|s| s.message_count).unwrap_or(0),
        chunk_indexes: summary.chunk_indexes.len(),
    }
}

/// Writes a bag and remembers what was written, as JSON, for the checks.
struct Catalog {
    /// Also write service and action parts (rosbags resolves their
    /// unqualified field types in the `action`/`srv` namespace, where ROS
    /// looks in `msg`, so those bags are checked in Rust only).
    parts: bool,
    bag: BagWriter,
    written: Vec<(String, String, u64, Value)>,
    qos: BTreeMap<String, Qos>,
}

impl Catalog {
    fn put<M: RosMessage>(&mut self, topic: &str, qos: Qos, stamp_ns: u64, msg: M) {
        if !self.parts && M::KIND != "msg" {
            return;
        }
        let t = self.bag.add_topic::<M>(topic, qos).unwrap();
        self.qos.insert(topic.to_string(), qos);
        self.bag.write(&t, stamp_ns, &msg).unwrap();
        self.written.push((
            topic.to_string(),
            M::TYPE_NAME.to_string(),
            stamp_ns,
            serde_json::to_value(&msg).unwrap(),
        ));
    }
}

fn h(stamp_ns: i64, frame: &str) -> Header {
    Header::new(stamp_ns, frame)
}

/// One message of every declared type, with values that are not defaults.
fn write_catalog(dir: &Path, options: BagOptions, parts: bool) -> Catalog {
    let mut c = Catalog {
        parts,
        bag: BagWriter::create_with(dir, options).unwrap(),
        written: Vec::new(),
        qos: BTreeMap::new(),
    };
    let t0: u64 = 1_000_000_000;
    let q = Qos::default_profile();
    let jtp = JointTrajectoryPoint {
        positions: vec![0.01, 0.02],
        velocities: vec![0.1, -0.1],
        accelerations: vec![],
        effort: vec![5.5, 6.5],
        time_from_start: Duration::from_secs_f64(0.75),
    };
    let mdof = MultiDOFJointTrajectoryPoint {
        transforms: vec![Transform {
            translation: Vector3::from([1.0, 2.0, 3.0]),
            rotation: Quaternion {
                x: 0.0,
                y: 0.6,
                z: 0.0,
                w: 0.8,
            },
        }],
        velocities: vec![Twist {
            linear: Vector3::from([0.1, 0.0, 0.0]),
            angular: Vector3::from([0.0, 0.0, 0.2]),
        }],
        accelerations: vec![],
        time_from_start: Duration::from_nanos(123),
    };
    c.put(
        "/clock",
        Qos::clock(),
        t0,
        Clock {
            clock: Time::from_nanos(t0 as i64),
        },
    );
    c.put(
        "/time",
        q,
        t0 + 1,
        Time {
            sec: -3,
            nanosec: 999_999_999,
        },
    );
    c.put("/duration", q, t0 + 1, Duration::from_nanos(2_500_000_001));
    c.put("/header", q, t0 + 2, h(42, "frame_ü"));
    c.put(
        "/robot_description",
        Qos::transient_local(),
        t0 + 2,
        std_msgs::String {
            data: "<robot name=\"gripper\">\n  <link name=\"base\"/>\n</robot>".into(),
        },
    );
    c.put(
        "/color",
        q,
        t0 + 3,
        ColorRGBA {
            r: 0.1,
            g: 0.2,
            b: 0.3,
            a: 0.4,
        },
    );
    c.put("/vector3", q, t0 + 3, Vector3::from([1e-9, -2.0, 3e9]));
    c.put("/point", q, t0 + 3, Point::from([0.5, 0.25, -0.125]));
    c.put(
        "/quaternion",
        q,
        t0 + 3,
        Quaternion {
            x: 0.5,
            y: -0.5,
            z: 0.5,
            w: -0.5,
        },
    );
    c.put(
        "/pose",
        q,
        t0 + 4,
        Pose {
            position: Point::from([1.0, 2.0, 3.0]),
            orientation: Quaternion::default(),
        },
    );
    c.put("/transform", q, t0 + 4, mdof.transforms[0]);
    c.put("/twist", q, t0 + 4, mdof.velocities[0]);
    c.put(
        "/wrench",
        q,
        t0 + 4,
        Wrench {
            force: Vector3::from([1.0, 2.0, 3.0]),
            torque: Vector3::from([-1.0, -2.0, -3.0]),
        },
    );
    c.put(
        "/rheograsp/contact/finger_left",
        q,
        t0 + 5,
        WrenchStamped {
            header: h(t0 as i64 + 5, "finger_left"),
            wrench: Wrench {
                force: Vector3::from([0.0, 35.0, 0.0]),
                torque: Vector3::from([0.0, 0.0, 0.07]),
            },
        },
    );
    c.put(
        "/tf",
        q,
        t0 + 5,
        TFMessage {
            transforms: vec![
                TransformStamped {
                    header: h(t0 as i64 + 5, "world"),
                    child_frame_id: "base_link".into(),
                    transform: mdof.transforms[0],
                },
                TransformStamped {
                    header: h(t0 as i64 + 5, "base_link"),
                    child_frame_id: "finger_left".into(),
                    transform: Transform::default(),
                },
            ],
        },
    );
    c.put(
        "/transform_stamped",
        q,
        t0 + 5,
        TransformStamped {
            header: h(1, "a"),
            child_frame_id: "b".into(),
            transform: Transform::default(),
        },
    );
    c.put(
        "/joint_states",
        q,
        t0 + 6,
        JointState {
            header: h(t0 as i64 + 6, ""),
            name: vec!["finger_left_joint".into(), "finger_right_joint".into()],
            position: vec![0.012, 0.012],
            velocity: vec![-0.001, -0.001],
            effort: vec![35.0, 35.0],
        },
    );
    c.put(
        "/point_field",
        q,
        t0 + 6,
        PointField {
            name: "intensity".into(),
            offset: 12,
            datatype: PointField::FLOAT64,
            count: 3,
        },
    );
    let mut cloud_data = Vec::new();
    for v in [0.5f32, 1.5, 2.5] {
        cloud_data.extend_from_slice(&v.to_le_bytes());
    }
    cloud_data.extend_from_slice(&[1, 0, 0, 0]);
    c.put(
        "/rheograsp/nodes",
        Qos::sensor_data(),
        t0 + 7,
        PointCloud2 {
            header: h(t0 as i64 + 7, "world"),
            height: 1,
            width: 1,
            fields: rheograsp::ros::record::node_cloud_fields(),
            is_bigendian: false,
            point_step: 16,
            row_step: 16,
            data: cloud_data,
            is_dense: true,
        },
    );
    let image = CompressedImage {
        header: h(3, "camera"),
        format: "png".into(),
        data: vec![0x89, b'P', b'N', b'G'],
    };
    c.put("/compressed_image", q, t0 + 7, image.clone());
    c.put(
        "/rheograsp/mesh",
        q,
        t0 + 8,
        Marker {
            header: h(t0 as i64 + 8, "world"),
            ns: "rheograsp".into(),
            id: 7,
            type_: Marker::TRIANGLE_LIST,
            action: Marker::ADD,
            pose: Pose::default(),
            scale: Vector3::from([1.0, 1.0, 1.0]),
            color: ColorRGBA {
                r: 0.9,
                g: 0.8,
                b: 0.6,
                a: 1.0,
            },
            lifetime: Duration::from_secs_f64(0.5),
            frame_locked: true,
            points: vec![
                Point::from([0.0, 0.0, 0.0]),
                Point::from([0.01, 0.0, 0.0]),
                Point::from([0.0, 0.01, 0.0]),
            ],
            colors: vec![ColorRGBA {
                r: 1.0,
                g: 0.0,
                b: 0.0,
                a: 1.0,
            }],
            texture_resource: "embedded://tex".into(),
            texture: image,
            uv_coordinates: vec![UVCoordinate { u: 0.25, v: 0.75 }],
            text: "dough".into(),
            mesh_resource: "package://rheograsp/meshes/pad.stl".into(),
            mesh_file: MeshFile {
                filename: "pad.stl".into(),
                data: vec![1, 2, 3, 4, 5],
            },
            mesh_use_embedded_materials: true,
        },
    );
    c.put("/uv", q, t0 + 8, UVCoordinate { u: 0.5, v: 1.0 });
    c.put(
        "/mesh_file",
        q,
        t0 + 8,
        MeshFile {
            filename: "x.obj".into(),
            data: vec![],
        },
    );
    c.put(
        "/joint_trajectory",
        q,
        t0 + 9,
        JointTrajectory {
            header: h(0, "base_link"),
            joint_names: vec!["a".into(), "b".into()],
            points: vec![jtp.clone(), JointTrajectoryPoint::default()],
        },
    );
    c.put("/joint_trajectory_point", q, t0 + 9, jtp.clone());
    c.put(
        "/multi_dof_trajectory",
        q,
        t0 + 9,
        MultiDOFJointTrajectory {
            header: h(9, "world"),
            joint_names: vec!["float".into()],
            points: vec![mdof.clone()],
        },
    );
    c.put("/multi_dof_point", q, t0 + 9, mdof.clone());
    let status = DiagnosticStatus {
        level: DiagnosticStatus::ERROR,
        name: "rheograsp: physics".into(),
        message: "rate below target".into(),
        hardware_id: "sim".into(),
        values: vec![
            KeyValue::new("rate_hz", 480.25),
            KeyValue::new("rejected_commands", 3),
        ],
    };
    c.put(
        "/diagnostics",
        q,
        t0 + 10,
        DiagnosticArray {
            header: h(t0 as i64 + 10, ""),
            status: vec![status.clone()],
        },
    );
    c.put("/diagnostic_status", q, t0 + 10, status);
    c.put("/key_value", q, t0 + 10, KeyValue::new("k", "v"));
    let cmd = GripperCommand {
        position: 0.03,
        max_effort: 20.0,
    };
    c.put("/gripper_command", q, t0 + 11, cmd);
    c.put(
        "/gripper_goal",
        q,
        t0 + 11,
        GripperCommandGoal { command: cmd },
    );
    c.put(
        "/gripper_result",
        q,
        t0 + 11,
        GripperCommandResult {
            position: 0.021,
            effort: 19.9,
            stalled: true,
            reached_goal: false,
        },
    );
    c.put(
        "/gripper_feedback",
        q,
        t0 + 11,
        GripperCommandFeedback {
            position: 0.025,
            effort: 3.0,
            stalled: false,
            reached_goal: true,
        },
    );
    let tol = JointTolerance {
        name: "a".into(),
        position: 0.01,
        velocity: -1.0,
        acceleration: 0.0,
    };
    let ctol = JointComponentTolerance {
        joint_name: "float".into(),
        component: JointComponentTolerance::TRANSLATION,
        position: 0.002,
        velocity: 0.0,
        acceleration: 1.0,
    };
    c.put("/joint_tolerance", q, t0 + 12, tol.clone());
    c.put("/joint_component_tolerance", q, t0 + 12, ctol.clone());
    c.put(
        "/fjt_goal",
        q,
        t0 + 12,
        FollowJointTrajectoryGoal {
            trajectory: JointTrajectory {
                header: h(0, "base_link"),
                joint_names: vec!["a".into()],
                points: vec![jtp.clone()],
            },
            multi_dof_trajectory: MultiDOFJointTrajectory::default(),
            path_tolerance: vec![tol.clone()],
            component_path_tolerance: vec![ctol.clone()],
            goal_tolerance: vec![tol],
            component_goal_tolerance: vec![],
            goal_time_tolerance: Duration::from_secs_f64(0.1),
        },
    );
    c.put(
        "/fjt_result",
        q,
        t0 + 12,
        FollowJointTrajectoryResult {
            error_code: FollowJointTrajectoryResult::GOAL_TOLERANCE_VIOLATED,
            error_string: "a: 0.02 > 0.01".into(),
        },
    );
    c.put(
        "/fjt_feedback",
        q,
        t0 + 12,
        FollowJointTrajectoryFeedback {
            header: h(12, ""),
            joint_names: vec!["a".into()],
            desired: jtp.clone(),
            actual: JointTrajectoryPoint {
                positions: vec![0.011],
                ..Default::default()
            },
            error: JointTrajectoryPoint {
                positions: vec![-0.001],
                ..Default::default()
            },
            multi_dof_joint_names: vec!["float".into()],
            multi_dof_desired: mdof.clone(),
            multi_dof_actual: mdof.clone(),
            multi_dof_error: MultiDOFJointTrajectoryPoint::default(),
        },
    );
    c.put(
        "/trigger_request",
        q,
        t0 + 13,
        TriggerRequest {
            structure_needs_at_least_one_member: 0,
        },
    );
    c.put(
        "/trigger_response",
        q,
        t0 + 13,
        TriggerResponse {
            success: false,
            message: "busy".into(),
        },
    );
    let uuid = UUID {
        uuid: std::array::from_fn(|i| (i * 17) as u8),
    };
    c.put("/uuid", q, t0 + 14, uuid);
    let info = GoalInfo {
        goal_id: uuid,
        stamp: Time::from_nanos(77),
    };
    c.put("/goal_info", q, t0 + 14, info);
    let gs = GoalStatus {
        goal_info: info,
        status: GoalStatus::STATUS_ABORTED,
    };
    c.put("/goal_status", q, t0 + 14, gs);
    c.put(
        "/goal_status_array",
        q,
        t0 + 14,
        GoalStatusArray {
            status_list: vec![gs, GoalStatus::default()],
        },
    );
    // A second message on a topic, later.
    c.put(
        "/clock",
        Qos::clock(),
        t0 + 2_000_000_000,
        Clock {
            clock: Time::from_nanos(3_000_000_000),
        },
    );
    c
}

fn qos_names(q: &Qos) -> Value {
    use rheograsp::ros::bag::{Durability, History, Reliability};
    json!([
        match q.history {
            History::KeepLast => "keep_last",
            History::KeepAll => "keep_all",
        },
        q.depth,
        match q.reliability {
            Reliability::Reliable => "reliable",
            Reliability::BestEffort => "best_effort",
        },
        match q.durability {
            Durability::Volatile => "volatile",
            Durability::TransientLocal => "transient_local",
        }
    ])
}

/// The expectations for read_bag.py: what was written (not what was read).
fn expected_json(written: &[(String, String, u64, Value)], qos: &BTreeMap<String, Qos>) -> Value {
    let mut topics = serde_json::Map::new();
    for (topic, ty, _, _) in written {
        let e = topics
            .entry(topic.clone())
            .or_insert_with(|| json!({"type": ty, "count": 0, "qos": qos_names(&qos[topic])}));
        e["count"] = json!(e["count"].as_u64().unwrap() + 1);
    }
    let start = written.iter().map(|w| w.2).min().unwrap();
    let end = written.iter().map(|w| w.2).max().unwrap();
    json!({
        "metadata": {
            "message_count": written.len(),
            "start_ns": start,
            "duration_ns": end - start,
            "topics": topics,
        },
        "messages": written.iter().map(|(t, ty, s, m)| json!({"topic": t, "type": ty, "stamp_ns": s, "msg": m})).collect::<Vec<_>>(),
    })
}

/// Runs tests/python/read_bag.py on a bag. Outside CI a missing `rosbags`
/// skips with a note; under CI=true it fails.
fn check_with_rosbags(dir: &Path, expected: &Value) {
    let in_ci = std::env::var("CI").map(|v| v == "true").unwrap_or(false);
    let probe = Command::new("python3")
        .args(["-c", "import rosbags.highlevel, numpy"])
        .output();
    if !matches!(&probe, Ok(o) if o.status.success()) {
        if in_ci {
            panic!("CI=true but python3 with the PyPI package `rosbags` is not available (pip install rosbags)");
        }
        eprintln!(
            "skipping the rosbags check: python3 -c 'import rosbags' failed (pip install rosbags)"
        );
        return;
    }
    let json_path = dir.with_extension("expected.json");
    std::fs::write(&json_path, serde_json::to_vec(expected).unwrap()).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/read_bag.py");
    let out = Command::new("python3")
        .arg(script)
        .arg(dir)
        .arg(&json_path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "read_bag.py failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        summary["messages"],
        json!(expected["messages"].as_array().unwrap().len())
    );
    eprintln!("rosbags: {summary}");
}

#[test]
fn catalog_bag_reads_back_with_mcap_and_rosbags() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, compression) in [
        ("plain", BagCompression::None),
        ("zstd", BagCompression::Zstd),
        ("lz4", BagCompression::Lz4),
    ] {
        let dir = tmp.path().join(name);
        let options = BagOptions {
            compression,
            chunk_size: 4096, // several chunks
            ..Default::default()
        };
        let parts = compression == BagCompression::None;
        let c = write_catalog(&dir, options, parts);
        assert!(!dir.exists(), "the bag appears only when finished");
        let (written, qos) = (c.written, c.qos);
        assert_eq!(c.bag.finish().unwrap(), dir);
        // The folder holds exactly metadata.yaml and the MCAP file.
        let mut files: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        files.sort();
        let mut want_files = vec!["metadata.yaml".to_string(), format!("{name}_0.mcap")];
        want_files.sort();
        assert_eq!(files, want_files);
        let leftovers: Vec<_> = std::fs::read_dir(tmp.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");

        let read = read_bag(&dir);
        assert_eq!(read.profile, "ros2");
        assert_eq!(read.stats_count, written.len() as u64);
        assert!(
            read.chunk_indexes > 1,
            "{name}: {} chunks",
            read.chunk_indexes
        );
        // Every message, decoded with the Rust types, equals what was written.
        let mut got = read.messages.clone();
        let mut want = written.clone();
        got.sort_by(|a, b| (a.2, &a.0).cmp(&(b.2, &b.0)));
        want.sort_by(|a, b| (a.2, &a.0).cmp(&(b.2, &b.0)));
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(&want) {
            assert_eq!(g, w);
        }
        // Schemas and channels as rosbag2 writes them.
        for (topic, (schema, enc, text, msg_enc, meta)) in &read.channels {
            let ty = &written.iter().find(|w| &w.0 == topic).unwrap().1;
            assert_eq!(schema, ty);
            assert_eq!(enc, "ros2msg");
            assert_eq!(text, &rheograsp::ros::definition(ty).unwrap());
            assert_eq!(msg_enc, "cdr");
            assert!(meta["offered_qos_profiles"].starts_with("- history: keep_last\n  depth: "));
            assert!(meta.contains_key("topic_type_hash"));
        }
        let joint_meta = &read.channels["/rheograsp/nodes"].4["offered_qos_profiles"];
        assert!(
            joint_meta.contains("reliability: best_effort"),
            "{joint_meta}"
        );
        // The rosbag2 metadata record repeats metadata.yaml.
        assert_eq!(read.rosbag2_metadata["ROS_DISTRO"], "jazzy");
        let yaml = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
        let inner: String = yaml
            .lines()
            .skip(1)
            .map(|l| format!("{}\n", l.strip_prefix("  ").unwrap()))
            .collect();
        assert!(yaml.starts_with(
            "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n"
        ));
        assert_eq!(read.rosbag2_metadata["serialized_metadata"], inner);
        assert!(yaml.contains(&format!("  message_count: {}\n", written.len())));
        assert!(yaml.contains("  duration:\n    nanoseconds: 2000000000\n"));
        assert!(yaml.contains("  starting_time:\n    nanoseconds_since_epoch: 1000000000\n"));
        assert!(yaml.contains(&format!("  relative_file_paths:\n    - {name}_0.mcap\n")));

        if !parts {
            check_with_rosbags(&dir, &expected_json(&written, &qos));
        }
    }
}

#[test]
fn unfinished_or_failing_bags_leave_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    {
        let mut bag = BagWriter::create(&dir).unwrap();
        let t = bag.add_topic::<Clock>("/clock", Qos::clock()).unwrap();
        bag.write(&t, 5, &Clock::default()).unwrap();
        // dropped without finish (an error path of the caller)
    }
    assert!(!dir.exists());
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 0);

    std::fs::create_dir(&dir).unwrap();
    assert!(matches!(BagWriter::create(&dir), Err(BagError::Exists(_))));
    std::fs::remove_dir(&dir).unwrap();

    let mut bag = BagWriter::create(&dir).unwrap();
    for bad in ["clock", "/", "/a//b", "/9a", "/a-b", "/a__b", "/a/"] {
        let e = bag.add_topic::<Clock>(bad, Qos::clock()).unwrap_err();
        assert!(matches!(e, BagError::TopicName(_)), "{bad}: {e}");
    }
    bag.add_topic::<Clock>("/x", Qos::clock()).unwrap();
    let e = bag
        .add_topic::<JointState>("/x", Qos::default())
        .unwrap_err();
    assert!(e.to_string().contains("rosgraph_msgs/msg/Clock"), "{e}");
    // A topic handle of another bag is refused.
    let other_dir = tmp.path().join("other");
    let mut other = BagWriter::create(&other_dir).unwrap();
    let foreign = other.add_topic::<Clock>("/x", Qos::clock()).unwrap();
    assert!(matches!(
        bag.write(&foreign, 0, &Clock::default()),
        Err(BagError::ForeignTopic(_))
    ));
    // An empty bag is a valid bag.
    let path = bag.finish().unwrap();
    let read = read_bag(&path);
    assert!(read.messages.is_empty());
    drop(other);
    assert!(!other_dir.exists());
}

/// A synthetic 2D grasp: a square slab squeezed by two fingers.
#[test]
fn recorder_writes_every_topic_with_the_frame_values() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("grasp");
    let mut rec = BagRecorder::create(&dir, RecorderOptions::default()).unwrap();
    // 2D mesh: unit square (0.02 m) of two triangles, CCW boundary.
    let p2 = [[0.0, 0.0], [0.02, 0.0], [0.02, 0.02], [0.0, 0.02]];
    let tris2 = [[0, 1, 2], [0, 2, 3]];
    let edges = [(0, 1), (1, 2), (2, 3), (3, 0)];
    // Closing plane: x-z plane of the world, normal -y... use ex = x, ey = z.
    let (pos, tris) = slab_surface(
        &p2,
        &tris2,
        &edges,
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        0.01,
    );
    assert_eq!(pos.len(), 8);
    assert_eq!(tris.len(), 4 + 8);
    // The slab surface is closed and outward: its divergence-theorem volume
    // is the slab's volume, 0.02 * 0.02 * 0.01.
    let vol: f64 = tris
        .iter()
        .map(|t| {
            let (a, b, c) = (pos[t[0]], pos[t[1]], pos[t[2]]);
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0
        })
        .sum();
    assert!((vol - 4e-6).abs() < 1e-15, "{vol}");
    let contact: Vec<bool> = (0..8).map(|i| i % 2 == 0).collect();
    let joints = JointSample {
        names: vec!["left".into(), "right".into()],
        position: vec![0.01, 0.01],
        velocity: vec![0.0, 0.0],
        effort: vec![10.0, 10.0],
    };
    let mut expected_frames = Vec::new();
    for k in 0..5 {
        let t = 0.01 * k as f64;
        let f = 2.0 * k as f64;
        let wrenches = vec![
            LinkWrench {
                link: "finger_left".into(),
                frame_id: "finger_left".into(),
                force: [f, 0.0, 0.0],
                torque: [0.0, 0.001 * f, 0.0],
            },
            LinkWrench {
                link: "finger-right".into(),
                frame_id: "finger-right".into(),
                force: [-f, 0.0, 0.0],
                torque: [0.0, 0.0, 0.0],
            },
        ];
        let transforms = vec![FramePose {
            parent: "world".into(),
            child: "finger_left".into(),
            translation: [-0.01 + 0.001 * k as f64, 0.0, 0.01],
            rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
        }];
        let frame = SimFrame {
            t,
            node_positions: &pos,
            node_contact: &contact,
            surface_triangles: &tris,
            wrenches: &wrenches,
            support_wrench: Some([0.0, 0.0, 0.05, 0.0, 0.0, 0.0]),
            joints: &joints,
            transforms: &transforms,
        };
        rec.record(&frame).unwrap();
        expected_frames.push((t, f));
    }
    // Going back in time or bad sizes are refused, naming the problem.
    let bad = SimFrame {
        t: 0.0,
        node_positions: &pos,
        node_contact: &[],
        surface_triangles: &tris,
        wrenches: &[],
        support_wrench: None,
        joints: &joints,
        transforms: &[],
    };
    assert!(rec
        .record(&bad)
        .unwrap_err()
        .to_string()
        .contains("time goes back"));
    let bad_tri = [[0usize, 1, 99]];
    let bad = SimFrame {
        t: 1.0,
        surface_triangles: &bad_tri,
        ..bad
    };
    assert!(rec.record(&bad).unwrap_err().to_string().contains("99"));
    rec.write_static_transforms(
        0.0,
        &[FramePose {
            parent: "world".into(),
            child: "table".into(),
            translation: [0.0, 0.0, -0.001],
            rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
        }],
    )
    .unwrap();
    assert_eq!(rec.frames(), 5);
    let dir = rec.finish().unwrap();

    let read = read_bag(&dir);
    let topics: Vec<&String> = read.channels.keys().collect();
    assert_eq!(
        topics,
        vec![
            "/clock",
            "/joint_states",
            "/rheograsp/contact/finger_left",
            "/rheograsp/contact/finger_right",
            "/rheograsp/mesh",
            "/rheograsp/nodes",
            "/rheograsp/support_wrench",
            "/tf",
            "/tf_static"
        ]
    );
    let on = |topic: &str| -> Vec<&(String, String, u64, Value)> {
        read.messages.iter().filter(|m| m.0 == topic).collect()
    };
    assert_eq!(on("/clock").len(), 5);
    for (m, (t, f)) in on("/rheograsp/contact/finger_left")
        .iter()
        .zip(&expected_frames)
    {
        let stamp = (t * 1e9).round() as u64;
        assert_eq!(m.2, stamp);
        let w: WrenchStamped = serde_json::from_value(m.3.clone()).unwrap();
        assert_eq!(w.header.stamp, Time::from_nanos(stamp as i64));
        assert_eq!(w.header.frame_id, "finger_left");
        assert_eq!(w.wrench.force, Vector3::from([*f, 0.0, 0.0]));
        assert_eq!(w.wrench.torque, Vector3::from([0.0, 0.001 * f, 0.0]));
    }
    for m in on("/rheograsp/mesh") {
        let marker: Marker = serde_json::from_value(m.3.clone()).unwrap();
        assert_eq!(marker.type_, 11);
        assert_eq!(marker.header.frame_id, "world");
        assert_eq!(marker.points.len(), 3 * tris.len());
        for (k, t) in tris.iter().enumerate() {
            for j in 0..3 {
                assert_eq!(marker.points[3 * k + j], Point::from(pos[t[j]]));
            }
        }
    }
    for m in on("/rheograsp/nodes") {
        let cloud: PointCloud2 = serde_json::from_value(m.3.clone()).unwrap();
        assert_eq!((cloud.width, cloud.height, cloud.point_step), (8, 1, 16));
        assert_eq!(cloud.data.len(), 8 * 16);
        let names: Vec<&str> = cloud.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["x", "y", "z", "contact"]);
        for (i, p) in pos.iter().enumerate() {
            let b = &cloud.data[16 * i..16 * i + 16];
            for k in 0..3 {
                let v = f32::from_le_bytes(b[4 * k..4 * k + 4].try_into().unwrap());
                assert_eq!(v, p[k] as f32);
            }
            assert_eq!(b[12], u8::from(i % 2 == 0));
        }
    }
    let js: JointState = serde_json::from_value(on("/joint_states")[4].3.clone()).unwrap();
    assert_eq!(js.name, ["left", "right"]);
    assert_eq!(js.effort, [10.0, 10.0]);
    let tf: TFMessage = serde_json::from_value(on("/tf")[2].3.clone()).unwrap();
    assert_eq!(tf.transforms[0].child_frame_id, "finger_left");
    assert!((tf.transforms[0].transform.translation.x - (-0.008)).abs() < 1e-15);
    let sup: WrenchStamped =
        serde_json::from_value(on("/rheograsp/support_wrench")[0].3.clone()).unwrap();
    assert_eq!(sup.wrench.force.z, 0.05);
    assert!(read.channels["/tf_static"].4["offered_qos_profiles"]
        .contains("durability: transient_local"));

    // rosbags: what the Rust side read is what rosbags reads.
    let qos: BTreeMap<String, Qos> = read
        .channels
        .iter()
        .map(|(t, c)| {
            let q = match t.as_str() {
                "/clock" => Qos::clock(),
                "/rheograsp/nodes" => Qos::sensor_data(),
                "/tf_static" => Qos::transient_local(),
                "/tf" => Qos {
                    depth: 100,
                    ..Qos::default_profile()
                },
                _ => Qos::default_profile(),
            };
            assert!(c.4["offered_qos_profiles"].contains(&format!("depth: {}\n", q.depth)));
            (t.clone(), q)
        })
        .collect();
    check_with_rosbags(&dir, &expected_json(&read.messages, &qos));
}

// ---------------------------------------------------------------------------
// `--bag` on trials and scenes: the bag read back by two readers (the mcap
// crate here, the PyPI `rosbags` package in tests/python/bag_series.py) into
// the same series, which must reproduce the run's own outputs.

/// The bag's series as tests/python/bag_series.py prints them, read with
/// the mcap crate and this crate's CDR decoder.
fn bag_series_mcap(dir: &Path) -> Value {
    let name = dir.file_name().unwrap().to_string_lossy();
    let bytes = std::fs::read(dir.join(format!("{name}_0.mcap"))).unwrap();
    let ns = |t: &Time| t.sec as i64 * 1_000_000_000 + t.nanosec as i64;
    let mut clock = Vec::new();
    let mut wrench: BTreeMap<String, Vec<Value>> = BTreeMap::new();
    let mut tf: BTreeMap<String, Vec<Value>> = BTreeMap::new();
    let mut tf_static = Vec::new();
    let mut nodes = Vec::new();
    let mut mesh = Vec::new();
    let mut joint_states = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let ty = m.channel.schema.as_ref().unwrap().name.clone();
        match ty.as_str() {
            "rosgraph_msgs/msg/Clock" => {
                clock.push(ns(&decode_cdr::<Clock>(&m.data).unwrap().clock))
            }
            "geometry_msgs/msg/WrenchStamped" => {
                let w: WrenchStamped = decode_cdr(&m.data).unwrap();
                let (f, t) = (w.wrench.force, w.wrench.torque);
                wrench
                    .entry(m.channel.topic.clone())
                    .or_default()
                    .push(json!([
                        ns(&w.header.stamp),
                        w.header.frame_id,
                        f.x,
                        f.y,
                        f.z,
                        t.x,
                        t.y,
                        t.z
                    ]));
            }
            "tf2_msgs/msg/TFMessage" => {
                for ts in decode_cdr::<TFMessage>(&m.data).unwrap().transforms {
                    let (p, q) = (ts.transform.translation, ts.transform.rotation);
                    if m.channel.topic == "/tf_static" {
                        tf_static.push(json!([
                            ts.header.frame_id,
                            ts.child_frame_id,
                            p.x,
                            p.y,
                            p.z,
                            q.x,
                            q.y,
                            q.z,
                            q.w
                        ]));
                    } else {
                        tf.entry(ts.child_frame_id.clone())
                            .or_default()
                            .push(json!([
                                ns(&ts.header.stamp),
                                ts.header.frame_id,
                                p.x,
                                p.y,
                                p.z,
                                q.x,
                                q.y,
                                q.z,
                                q.w
                            ]));
                    }
                }
            }
            "sensor_msgs/msg/PointCloud2" => {
                let c: PointCloud2 = decode_cdr(&m.data).unwrap();
                let field = |n: &str| c.fields.iter().find(|f| f.name == n).unwrap().clone();
                let (fx, fy, fz, fc) = (field("x"), field("y"), field("z"), field("contact"));
                assert!([&fx, &fy, &fz]
                    .iter()
                    .all(|f| f.datatype == PointField::FLOAT32));
                assert_eq!(fc.datatype, PointField::UINT8);
                let n = (c.width * c.height) as usize;
                let f32_at = |i: usize, f: &PointField| {
                    let o = i * c.point_step as usize + f.offset as usize;
                    f32::from_le_bytes(c.data[o..o + 4].try_into().unwrap()) as f64
                };
                let xyz: Vec<Value> = (0..n)
                    .map(|i| json!([f32_at(i, &fx), f32_at(i, &fy), f32_at(i, &fz)]))
                    .collect();
                let flags: Vec<u8> = (0..n)
                    .map(|i| c.data[i * c.point_step as usize + fc.offset as usize])
                    .collect();
                nodes.push(json!([ns(&c.header.stamp), c.header.frame_id, xyz, flags]));
            }
            "visualization_msgs/msg/Marker" => {
                let mk: Marker = decode_cdr(&m.data).unwrap();
                let pts: Vec<Value> = mk.points.iter().map(|p| json!([p.x, p.y, p.z])).collect();
                mesh.push(json!([
                    ns(&mk.header.stamp),
                    mk.header.frame_id,
                    mk.type_,
                    pts
                ]));
            }
            "sensor_msgs/msg/JointState" => joint_states += 1,
            other => panic!("unexpected type {other} on {}", m.channel.topic),
        }
    }
    json!({"clock": clock, "wrench": wrench, "tf": tf, "tf_static": tf_static,
           "nodes": nodes, "mesh": mesh, "joint_states": joint_states})
}

/// The same series read by the PyPI `rosbags` package (None outside CI
/// when it is missing; under CI=true a missing package fails).
fn bag_series_rosbags(dir: &Path) -> Option<Value> {
    let in_ci = std::env::var("CI").map(|v| v == "true").unwrap_or(false);
    let probe = Command::new("python3")
        .args(["-c", "import rosbags.highlevel"])
        .output();
    if !matches!(&probe, Ok(o) if o.status.success()) {
        assert!(!in_ci, "CI=true but the PyPI package `rosbags` is missing");
        eprintln!("skipping the rosbags reader (pip install rosbags)");
        return None;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/bag_series.py");
    let out = Command::new("python3")
        .arg(script)
        .arg(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "bag_series.py: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).unwrap())
}

fn rheograsp_bin(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_rheograsp"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "rheograsp {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A CSV file as its header and rows of numbers.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect())
        .collect();
    (head, rows)
}

fn col(head: &[String], name: &str) -> usize {
    head.iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {head:?}"))
}

/// A per-step series (t in s from the stamps, values) of a bag topic.
type Series = Vec<(f64, Vec<f64>)>;

fn wrench_series(bag: &Value, topic: &str, frame: Option<&str>) -> Series {
    bag["wrench"][topic]
        .as_array()
        .unwrap_or_else(|| panic!("no {topic}"))
        .iter()
        .map(|r| {
            if let Some(f) = frame {
                assert_eq!(r[1], f, "{topic} frame");
            }
            (
                r[0].as_i64().unwrap() as f64 * 1e-9,
                (2..8).map(|k| r[k].as_f64().unwrap()).collect(),
            )
        })
        .collect()
}

/// The series at `t`: linear between the frames around it (the way the
/// scenarios sample their series between step ends).
fn at(series: &Series, t: f64) -> Vec<f64> {
    let k = series
        .iter()
        .position(|(tk, _)| *tk >= t - 1e-9)
        .unwrap_or_else(|| panic!("no frame at or after t = {t}"));
    if k == 0 || (series[k].0 - t).abs() <= 1e-9 {
        return series[k].1.clone();
    }
    let (t0, a) = &series[k - 1];
    let (t1, b) = &series[k];
    let w = (t - t0) / (t1 - t0);
    a.iter().zip(b).map(|(a, b)| a + w * (b - a)).collect()
}

fn close(a: f64, b: f64, scale: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-6 * scale + 1e-12,
        "{what}: bag {a} vs outputs {b} (scale {scale})"
    );
}

/// Rotates v by the unit quaternion (x, y, z, w).
fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        q[3], q[0], q[1], q[2],
    ));
    (r * nalgebra::Vector3::from(v)).into()
}

/// Checks common to every scenario bag: /clock per step with increasing
/// stamps, no joint states, the static object frame (2D: the object's y is
/// the world's z), mesh and nodes in the object frame on the same stamps.
fn check_frames(bag: &Value, dim: usize) {
    let clock: Vec<i64> = bag["clock"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_i64().unwrap())
        .collect();
    assert!(clock.len() > 2 && clock[0] == 0);
    assert!(
        clock.windows(2).all(|w| w[1] > w[0]),
        "clock not increasing"
    );
    assert_eq!(bag["joint_states"], 0, "instruments are not joints");
    let st = &bag["tf_static"].as_array().unwrap()[0];
    assert_eq!(
        (st[0].as_str(), st[1].as_str()),
        (Some("world"), Some("object"))
    );
    let q: [f64; 4] = std::array::from_fn(|k| st[5 + k].as_f64().unwrap());
    let up = rotate(
        q,
        if dim == 2 {
            [0.0, 1.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        },
    );
    assert!(
        (up[2] - 1.0).abs() < 1e-12,
        "object vertical -> world {up:?}"
    );
    let nodes = bag["nodes"].as_array().unwrap();
    let mesh = bag["mesh"].as_array().unwrap();
    assert_eq!(nodes.len(), mesh.len());
    assert!(nodes.len() >= 3 && nodes.len() < clock.len() + 1);
    for (n, m) in nodes.iter().zip(mesh) {
        assert_eq!(n[0], m[0]);
        assert_eq!(
            (n[1].as_str(), m[1].as_str()),
            (Some("object"), Some("object"))
        );
        assert_eq!(m[2], 11, "TRIANGLE_LIST");
        let pts = m[3].as_array().unwrap();
        assert!(!pts.is_empty() && pts.len() % 3 == 0);
        // every marker vertex is one of the nodes (f32 vs f64)
        let xyz = n[2].as_array().unwrap();
        let p0: Vec<f64> = pts[0]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!(xyz
            .iter()
            .any(|x| (0..3).all(|k| (x[k].as_f64().unwrap() - p0[k]).abs() < 1e-7)));
    }
    if dim == 2 {
        for n in nodes {
            assert!(n[2].as_array().unwrap().iter().all(|p| p[2] == 0.0));
        }
    }
}

/// The node positions of a bag frame at time t (s), if it recorded nodes.
fn nodes_at(bag: &Value, t: f64) -> Option<(Vec<[f64; 3]>, Vec<u8>)> {
    bag["nodes"].as_array().unwrap().iter().find_map(|n| {
        let tn = n[0].as_i64().unwrap() as f64 * 1e-9;
        ((tn - t).abs() < 1e-9).then(|| {
            (
                n[2].as_array()
                    .unwrap()
                    .iter()
                    .map(|p| std::array::from_fn(|k| p[k].as_f64().unwrap()))
                    .collect(),
                n[3].as_array()
                    .unwrap()
                    .iter()
                    .map(|c| c.as_u64().unwrap() as u8)
                    .collect(),
            )
        })
    })
}

fn same_shape(bag: &[[f64; 3]], out: &[Vec<f64>], what: &str) {
    assert_eq!(bag.len(), out.len(), "{what}: node count");
    for (i, (b, o)) in bag.iter().zip(out).enumerate() {
        for (k, got) in b.iter().enumerate() {
            let want = o.get(k).copied().unwrap_or(0.0);
            // float32 in the cloud: half an ulp of ~0.1 m is 4e-9 m
            assert!(
                (got - want).abs() < 1e-8,
                "{what}: node {i}[{k}] {got} vs {want}"
            );
        }
    }
}

fn shapes_json(out: &Path) -> Vec<(String, f64, Vec<Vec<f64>>)> {
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("shapes.json")).unwrap()).unwrap();
    s.as_object()
        .unwrap()
        .iter()
        .filter(|(_, v)| v.get("t").is_some())
        .map(|(k, v)| {
            (
                k.clone(),
                v["t"].as_f64().unwrap(),
                v["positions"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|p| {
                        p.as_array()
                            .unwrap()
                            .iter()
                            .map(|x| x.as_f64().unwrap())
                            .collect()
                    })
                    .collect(),
            )
        })
        .collect()
}

/// A trial's bag against forces.csv (bottom and pusher force at every
/// sample), shapes.json (every snapshot the bag has a cloud for; at least
/// initial, held and final) and mesh.json (the pushed nodes are the
/// contact-flagged ones before the release, none after).
fn check_trial_bag(bag: &Value, out: &Path, dim: usize, t_release: f64) {
    check_frames(bag, dim);
    let vert = dim - 1;
    let support = wrench_series(bag, "/rheograsp/support_wrench", Some("object"));
    let pusher = wrench_series(bag, "/rheograsp/contact/pusher", Some("object"));
    assert_eq!(support.len(), bag["clock"].as_array().unwrap().len());
    let (head, rows) = read_csv(&out.join("forces.csv"));
    let (cb, cp) = (col(&head, "bottom_force"), col(&head, "pusher_force"));
    let scale = rows
        .iter()
        .map(|r| r[cb].abs().max(r[cp].abs()))
        .fold(0.0, f64::max);
    assert!(scale > 0.0);
    // the first frame after the release (the pusher's series restarts at 0)
    let after = pusher
        .iter()
        .find(|(t, _)| *t > t_release + 1e-9)
        .unwrap()
        .0;
    for r in &rows {
        let t = r[0];
        close(
            -at(&support, t)[vert],
            r[cb],
            scale,
            &format!("bottom force at {t}"),
        );
        if !(t > t_release + 1e-9 && t < after + 1e-9) {
            close(
                at(&pusher, t)[vert],
                r[cp],
                scale,
                &format!("pusher force at {t}"),
            );
        }
    }
    let mesh: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("mesh.json")).unwrap()).unwrap();
    let pushed: Vec<usize> = mesh["top"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect();
    let mut matched = Vec::new();
    for (label, t, pos) in shapes_json(out) {
        if let Some((xyz, flags)) = nodes_at(bag, t) {
            same_shape(&xyz, &pos, &label);
            for (i, f) in flags.iter().enumerate() {
                let want = t <= t_release + 1e-9 && pushed.contains(&i);
                assert_eq!(*f == 1, want, "{label}: contact flag of node {i}");
            }
            matched.push(label);
        }
    }
    for l in ["initial", "held", "final"] {
        assert!(
            matched.iter().any(|m| m == l),
            "no cloud for {l}: {matched:?}"
        );
    }
}

/// A scene's bag against forces.csv (bottom force; each instrument's force
/// and moment on the object, from its wrench in its own frame turned back
/// with the TF rotation), instruments.csv (TF translations and angles) and
/// the contact counts (contact-flagged nodes of the cloud in that step).
fn check_scene_bag(bag: &Value, out: &Path, dim: usize, instruments: &[&str]) {
    check_frames(bag, dim);
    let vert = dim - 1;
    let (head, rows) = read_csv(&out.join("forces.csv"));
    let (phead, prows) = read_csv(&out.join("instruments.csv"));
    let support = bag["wrench"]
        .get("/rheograsp/support_wrench")
        .map(|_| wrench_series(bag, "/rheograsp/support_wrench", Some("object")));
    let scale = rows
        .iter()
        .flat_map(|r| r[1..].iter().map(|x| x.abs()))
        .fold(0.0, f64::max);
    let mut total_contacts = vec![0usize; rows.len()];
    for name in instruments {
        let w = wrench_series(bag, &format!("/rheograsp/contact/{name}"), Some(name));
        let tf: Series = bag["tf"][*name]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                assert_eq!(r[1], "object");
                (
                    r[0].as_i64().unwrap() as f64 * 1e-9,
                    (2..9).map(|k| r[k].as_f64().unwrap()).collect(),
                )
            })
            .collect();
        assert_eq!(w.len(), tf.len());
        // force and moment on the object, object frame: −R (bag wrench)
        let on_object: Series = w
            .iter()
            .zip(&tf)
            .map(|((t, v), (t2, p))| {
                assert_eq!(t, t2);
                let q = [p[3], p[4], p[5], p[6]];
                let f = rotate(q, [-v[0], -v[1], -v[2]]);
                let m = rotate(q, [-v[3], -v[4], -v[5]]);
                (*t, [f, m].concat())
            })
            .collect();
        // pose: translation, and the rotation vector (2D: its z = angle)
        let pose: Series = tf
            .iter()
            .map(|(t, p)| {
                let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    p[6], p[3], p[4], p[5],
                ));
                let rv = r.scaled_axis();
                (*t, vec![p[0], p[1], p[2], rv.x, rv.y, rv.z])
            })
            .collect();
        let cols: Vec<usize> = if dim == 2 {
            ["fx", "fy", "torque"]
                .iter()
                .map(|c| col(&head, &format!("{name}_{c}")))
                .collect()
        } else {
            ["fx", "fy", "fz", "mx", "my", "mz"]
                .iter()
                .map(|c| col(&head, &format!("{name}_{c}")))
                .collect()
        };
        let picks: Vec<usize> = if dim == 2 {
            vec![0, 1, 5]
        } else {
            (0..6).collect()
        };
        let pcols: Vec<usize> = if dim == 2 {
            ["x", "y", "angle"]
                .iter()
                .map(|c| col(&phead, &format!("{name}_{c}")))
                .collect()
        } else {
            ["x", "y", "z", "rx", "ry", "rz"]
                .iter()
                .map(|c| col(&phead, &format!("{name}_{c}")))
                .collect()
        };
        let ppicks: Vec<usize> = if dim == 2 {
            vec![0, 1, 5]
        } else {
            (0..6).collect()
        };
        let cc = col(&head, &format!("{name}_contacts"));
        for (k, r) in rows.iter().enumerate() {
            let t = r[0];
            let v = at(&on_object, t);
            for (c, p) in cols.iter().zip(&picks) {
                close(v[*p], r[*c], scale, &format!("{name} {} at {t}", head[*c]));
            }
            total_contacts[k] += r[cc] as usize;
            let pr = &prows[k];
            assert_eq!(pr[0], t);
            let v = at(&pose, t);
            for (c, p) in pcols.iter().zip(&ppicks) {
                close(v[*p], pr[*c], 1.0, &format!("{name} {} at {t}", phead[*c]));
            }
        }
    }
    let cb = col(&head, "bottom_force");
    let mut flagged_rows = 0;
    for (k, r) in rows.iter().enumerate() {
        let t = r[0];
        if let Some(s) = &support {
            close(
                -at(s, t)[vert],
                r[cb],
                scale,
                &format!("bottom force at {t}"),
            );
        }
        // the cloud of the step the sample fell in: its flags are the
        // nodes touching an instrument, as counted in forces.csv
        let step_t = bag["clock"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_i64().unwrap() as f64 * 1e-9)
            .find(|tk| *tk >= t - 1e-9)
            .unwrap();
        if let Some((_, flags)) = nodes_at(bag, step_t) {
            let n = flags.iter().filter(|f| **f == 1).count();
            if instruments.len() == 1 {
                assert_eq!(n, total_contacts[k], "contact flags at {t}");
            } else {
                assert!(n <= total_contacts[k], "contact flags at {t}");
            }
            flagged_rows += usize::from(n > 0);
        }
    }
    assert!(flagged_rows > 0, "no cloud with contacts");
    if out.join("shapes.json").exists() {
        let mut matched = Vec::new();
        for (label, t, pos) in shapes_json(out) {
            if let Some((xyz, _)) = nodes_at(bag, t) {
                same_shape(&xyz, &pos, &label);
                matched.push(label);
            }
        }
        assert!(
            matched.iter().any(|m| m == "final"),
            "no cloud for the final shape: {matched:?}"
        );
    }
}

fn check_both_readers(bag_dir: &Path, check: impl Fn(&Value)) {
    let mcap_series = bag_series_mcap(bag_dir);
    check(&mcap_series);
    if let Some(py) = bag_series_rosbags(bag_dir) {
        check(&py);
        assert_eq!(
            py["clock"], mcap_series["clock"],
            "the two readers disagree on /clock"
        );
        eprintln!(
            "rosbags read {} frames, {} clouds back",
            py["clock"].as_array().unwrap().len(),
            py["nodes"].as_array().unwrap().len()
        );
    }
}

const BAG_TRIAL: &str = r#"
name = "bagged"
[object]
width = 0.05
height = 0.05
thickness = 0.011
mass = 0.033
mesh = [4, 4]
[material]
preset = "sweets-2-free"
[protocol]
push = "center"
push_width = 0.02
velocity = 0.001
displacement = 0.003
t_push = 3.0
t_hold = 2.0
t_recover = 1.0
[output]
sample_interval = 0.25
extra_instants = [4.0]
"#;

#[test]
fn trial_bags_2d_and_3d_match_forces_and_shapes() {
    let tmp = tempfile::tempdir().unwrap();
    let three = BAG_TRIAL
        .replace(
            "[object]\n",
            "[object]\ndimension = 3\nshape = \"box\"\nstrain = \"corotational\"\n",
        )
        .replace("mesh = [4, 4]", "mesh = [2, 1, 2]");
    for (dim, toml) in [(2, BAG_TRIAL.to_string()), (3, three)] {
        let f = tmp.path().join(format!("trial{dim}.toml"));
        std::fs::write(&f, toml).unwrap();
        let out = tmp.path().join(format!("out{dim}"));
        rheograsp_bin(&[
            "trial",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--bag",
            "--quiet",
        ]);
        let bag = out.join("bag");
        assert!(bag.join("metadata.yaml").exists());
        // nothing of the staging folder is left
        let hidden: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect();
        assert!(hidden.is_empty(), "{hidden:?}");
        check_both_readers(&bag, |s| check_trial_bag(s, &out, dim, 5.0));
    }
}

#[test]
fn scene_bags_2d_and_3d_match_forces_poses_and_contacts() {
    let tmp = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (dim, file, names) in [
        (
            2,
            "config/scenes/fig4-5-semicircle-switching.toml",
            vec!["pusher"],
        ),
        (3, "config/scenes3d/ball-press-slab.toml", vec!["ball"]),
    ] {
        let out = tmp.path().join(format!("scene{dim}"));
        rheograsp_bin(&[
            "scene",
            root.join(file).to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--bag",
        ]);
        let bag = out.join("bag");
        check_both_readers(&bag, |s| check_scene_bag(s, &out, dim, &names));
    }
}
