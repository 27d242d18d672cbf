//! ROS 2 messages: CDR byte layouts worked out by hand, round trips, type
//! names and the rosbag2 definition text.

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
use rheograsp::ros::{decode_cdr, definition, encode_cdr, CdrError, RosMessage};

/// Little-endian byte builder; every padding is written out by the test.
struct Bytes(Vec<u8>);
impl Bytes {
    fn new() -> Self {
        Bytes(vec![0x00, 0x01, 0x00, 0x00])
    }
    fn u32(mut self, v: u32) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn i32(mut self, v: i32) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn f64(mut self, v: f64) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn raw(mut self, b: &[u8]) -> Self {
        self.0.extend_from_slice(b);
        self
    }
    fn pad(mut self, n: usize) -> Self {
        self.0.extend(std::iter::repeat_n(0u8, n));
        self
    }
}

#[test]
fn joint_state_layout_by_hand() {
    let msg = JointState {
        header: Header {
            stamp: Time { sec: 1, nanosec: 2 },
            frame_id: "base".into(),
        },
        name: vec!["j1".into(), "j2".into()],
        position: vec![0.25, -1.5],
        velocity: vec![3.0],
        effort: vec![],
    };
    // Offsets are from the start of the body (after the 4-byte header).
    let expected = Bytes::new()
        .i32(1) // 0: stamp.sec
        .u32(2) // 4: stamp.nanosec
        .u32(5) // 8: frame_id length incl. NUL
        .raw(b"base\0") // 12..17
        .pad(3) // 17..20: align the sequence length to 4
        .u32(2) // 20: name count
        .u32(3) // 24: "j1" length
        .raw(b"j1\0") // 28..31
        .pad(1) // 31..32
        .u32(3) // 32
        .raw(b"j2\0") // 36..39
        .pad(1) // 39..40
        .u32(2) // 40: position count
        .pad(4) // 44..48: align f64 to 8
        .f64(0.25) // 48
        .f64(-1.5) // 56
        .u32(1) // 64: velocity count
        .pad(4) // 68..72
        .f64(3.0) // 72
        .u32(0); // 80: effort count, end at 84
    assert_eq!(expected.0.len(), 4 + 84);
    let bytes = encode_cdr(&msg).unwrap();
    assert_eq!(bytes, expected.0);
    assert_eq!(decode_cdr::<JointState>(&expected.0).unwrap(), msg);
}

#[test]
fn wrench_stamped_layout_by_hand() {
    let msg = WrenchStamped {
        header: Header {
            stamp: Time {
                sec: 3,
                nanosec: 500_000_000,
            },
            frame_id: "link".into(),
        },
        wrench: Wrench {
            force: Vector3 {
                x: 1.0,
                y: -2.0,
                z: 70.5,
            },
            torque: Vector3 {
                x: 0.001,
                y: 0.0,
                z: -0.25,
            },
        },
    };
    let expected = Bytes::new()
        .i32(3)
        .u32(500_000_000)
        .u32(5) // 8
        .raw(b"link\0") // 12..17
        .pad(7) // 17..24: align f64 to 8
        .f64(1.0)
        .f64(-2.0)
        .f64(70.5)
        .f64(0.001)
        .f64(0.0)
        .f64(-0.25); // ends at 72
    assert_eq!(expected.0.len(), 4 + 72);
    assert_eq!(encode_cdr(&msg).unwrap(), expected.0);
    assert_eq!(decode_cdr::<WrenchStamped>(&expected.0).unwrap(), msg);
}

#[test]
fn fixed_arrays_bytes_and_bools_by_hand() {
    // UUID is uint8[16]: no length prefix.
    let uuid = UUID {
        uuid: std::array::from_fn(|i| i as u8 + 1),
    };
    let bytes = encode_cdr(&uuid).unwrap();
    assert_eq!(bytes.len(), 4 + 16);
    assert_eq!(&bytes[4..], &(1..=16).collect::<Vec<u8>>()[..]);
    // MeshFile: string then uint8[] as length + raw bytes.
    let mesh = MeshFile {
        filename: "a.stl".into(),
        data: vec![9, 8, 7],
    };
    let expected = Bytes::new()
        .u32(6)
        .raw(b"a.stl\0") // 4..10
        .pad(2) // align to 12
        .u32(3)
        .raw(&[9, 8, 7]);
    assert_eq!(encode_cdr(&mesh).unwrap(), expected.0);
    // GripperCommand result: two f64 then two one-byte bools.
    let r = GripperCommandResult {
        position: 0.02,
        effort: 35.0,
        stalled: true,
        reached_goal: false,
    };
    let expected = Bytes::new().f64(0.02).f64(35.0).raw(&[1, 0]);
    assert_eq!(encode_cdr(&r).unwrap(), expected.0);
    // An empty service request still has one byte.
    assert_eq!(encode_cdr(&TriggerRequest::default()).unwrap().len(), 5);
}

#[test]
fn big_endian_payloads_decode() {
    let mut be = vec![0x00, 0x00, 0x00, 0x00];
    be.extend_from_slice(&7i32.to_be_bytes());
    be.extend_from_slice(&9u32.to_be_bytes());
    assert_eq!(
        decode_cdr::<Clock>(&be).unwrap(),
        Clock {
            clock: Time { sec: 7, nanosec: 9 }
        }
    );
}

#[test]
fn bad_payloads_are_errors_naming_the_type() {
    let err = decode_cdr::<JointState>(&[0, 1]).unwrap_err();
    assert!(matches!(err, CdrError::TooShort { .. }));
    assert!(err.to_string().contains("sensor_msgs/msg/JointState"));
    let err = decode_cdr::<JointState>(&[0, 7, 0, 0, 1, 2, 3, 4]).unwrap_err();
    assert!(matches!(err, CdrError::Representation { .. }), "{err}");
    // A sequence count far beyond the payload.
    let truncated = Bytes::new()
        .i32(0)
        .u32(0)
        .u32(1)
        .raw(b"\0")
        .pad(3)
        .u32(1000);
    let err = decode_cdr::<JointState>(&truncated.0).unwrap_err();
    assert!(matches!(err, CdrError::Decode { .. }), "{err}");
    // Every prefix of a valid message fails cleanly (no panic).
    let full = encode_cdr(&sample_joint_state()).unwrap();
    for n in 0..full.len() {
        assert!(decode_cdr::<JointState>(&full[..n]).is_err(), "prefix {n}");
    }
}

fn sample_joint_state() -> JointState {
    JointState {
        header: Header::new(1_700_000_000_123_456_789, "world"),
        name: vec!["finger_left_joint".into(), "finger_right_joint".into()],
        position: vec![0.01, 0.01],
        velocity: vec![0.0, -0.002],
        effort: vec![12.5, 12.5],
    }
}

fn round_trip<M: RosMessage + PartialEq + std::fmt::Debug>(m: &M) {
    let bytes = encode_cdr(m).unwrap();
    assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
    let back: M = decode_cdr(&bytes).unwrap();
    assert_eq!(&back, m, "{}", M::TYPE_NAME);
}

#[test]
fn round_trips() {
    round_trip(&sample_joint_state());
    round_trip(&std_msgs::String {
        data: "<robot name=\"ü\"/>".into(),
    });
    round_trip(&Duration::from_nanos(-1_500_000_000));
    round_trip(&PointCloud2 {
        header: Header::new(5, "world"),
        height: 1,
        width: 2,
        fields: vec![PointField {
            name: "x".into(),
            offset: 0,
            datatype: PointField::FLOAT32,
            count: 1,
        }],
        is_bigendian: false,
        point_step: 4,
        row_step: 8,
        data: vec![1, 2, 3, 4, 5, 6, 7, 8],
        is_dense: true,
    });
    round_trip(&Marker {
        header: Header::new(5, "world"),
        ns: "mesh".into(),
        id: 3,
        type_: Marker::TRIANGLE_LIST,
        points: vec![Point::from([1.0, 2.0, 3.0]); 3],
        colors: vec![ColorRGBA {
            r: 1.0,
            g: 0.5,
            b: 0.0,
            a: 1.0,
        }],
        uv_coordinates: vec![UVCoordinate { u: 0.5, v: 0.25 }],
        mesh_file: MeshFile {
            filename: "x.obj".into(),
            data: vec![1, 2],
        },
        mesh_use_embedded_materials: true,
        ..Default::default()
    });
    round_trip(&TFMessage {
        transforms: vec![TransformStamped {
            header: Header::new(7, "world"),
            child_frame_id: "hand".into(),
            transform: Transform {
                translation: Vector3::from([0.1, 0.2, 0.3]),
                rotation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.5f64.sqrt(),
                    w: 0.5f64.sqrt(),
                },
            },
        }],
    });
    round_trip(&DiagnosticArray {
        header: Header::new(9, ""),
        status: vec![DiagnosticStatus {
            level: DiagnosticStatus::WARN,
            name: "rheograsp: physics".into(),
            message: "late".into(),
            hardware_id: "sim".into(),
            values: vec![KeyValue::new("rate_hz", 998.5)],
        }],
    });
    round_trip(&FollowJointTrajectoryGoal {
        trajectory: JointTrajectory {
            header: Header::new(0, "base"),
            joint_names: vec!["a".into()],
            points: vec![JointTrajectoryPoint {
                positions: vec![0.5],
                time_from_start: Duration::from_secs_f64(1.25),
                ..Default::default()
            }],
        },
        path_tolerance: vec![JointTolerance {
            name: "a".into(),
            position: 0.01,
            velocity: -1.0,
            acceleration: 0.0,
        }],
        component_goal_tolerance: vec![JointComponentTolerance {
            joint_name: "b".into(),
            component: JointComponentTolerance::ROTATION,
            position: 0.1,
            velocity: 0.0,
            acceleration: 0.0,
        }],
        goal_time_tolerance: Duration::from_nanos(250_000_000),
        ..Default::default()
    });
    round_trip(&TriggerResponse {
        success: true,
        message: "reset".into(),
    });
}

#[test]
fn time_split_keeps_nanosec_in_range() {
    let t = Time::from_nanos(-1);
    assert_eq!((t.sec, t.nanosec), (-1, 999_999_999));
    assert_eq!(t.to_nanos(), -1);
    let t = Time::from_nanos(2_000_000_001);
    assert_eq!((t.sec, t.nanosec), (2, 1));
    let far = Time::from_nanos(i64::MAX);
    assert_eq!(far.sec, i32::MAX);
    let ros2: ros2_client::builtin_interfaces::Time = Time::from_nanos(123_456_789_012).into();
    assert_eq!(ros2.to_nanos(), 123_456_789_012);
}

#[test]
fn type_names_follow_ros2_conventions() {
    assert_eq!(JointState::TYPE_NAME, "sensor_msgs/msg/JointState");
    assert_eq!(
        JointState::DDS_TYPE_NAME,
        "sensor_msgs::msg::dds_::JointState_"
    );
    assert_eq!(
        GripperCommandGoal::TYPE_NAME,
        "control_msgs/action/GripperCommand_Goal"
    );
    assert_eq!(
        TriggerResponse::DDS_TYPE_NAME,
        "std_srvs::srv::dds_::Trigger_Response_"
    );
    // ros2-client builds the same DDS name from its MessageTypeName.
    assert_eq!(
        rheograsp::ros::message_type_name::<WrenchStamped>().dds_msg_type(),
        WrenchStamped::DDS_TYPE_NAME
    );
}

const D80: &str =
    "================================================================================";

#[test]
fn definition_text_is_rosbag2s_concatenation() {
    // Worked out by hand from rosbag2's LocalMessageDefinitionSource: the
    // root text, then per file its dependencies in sorted order, depth first.
    let expected = [
        include_str!("../src/ros/msg/defs/geometry_msgs/msg/WrenchStamped.msg"),
        &format!("\n{D80}\nMSG: geometry_msgs/Wrench\n"),
        include_str!("../src/ros/msg/defs/geometry_msgs/msg/Wrench.msg"),
        &format!("\n{D80}\nMSG: geometry_msgs/Vector3\n"),
        include_str!("../src/ros/msg/defs/geometry_msgs/msg/Vector3.msg"),
        &format!("\n{D80}\nMSG: std_msgs/Header\n"),
        include_str!("../src/ros/msg/defs/std_msgs/msg/Header.msg"),
        &format!("\n{D80}\nMSG: builtin_interfaces/Time\n"),
        include_str!("../src/ros/msg/defs/builtin_interfaces/msg/Time.msg"),
    ]
    .concat();
    assert_eq!(WrenchStamped::definition(), expected);
    // TFMessage pulls Transform, Quaternion and Vector3 once each.
    let tf = TFMessage::definition();
    for dep in [
        "geometry_msgs/TransformStamped",
        "geometry_msgs/Transform",
        "geometry_msgs/Quaternion",
        "geometry_msgs/Vector3",
        "std_msgs/Header",
        "builtin_interfaces/Time",
    ] {
        assert_eq!(tf.matches(&format!("MSG: {dep}\n")).count(), 1, "{dep}");
    }
    // Marker in Jazzy depends on the texture and mesh file types.
    let marker = Marker::definition();
    for dep in [
        "sensor_msgs/CompressedImage",
        "visualization_msgs/UVCoordinate",
        "visualization_msgs/MeshFile",
        "std_msgs/ColorRGBA",
        "builtin_interfaces/Duration",
    ] {
        assert!(marker.contains(&format!("MSG: {dep}\n")), "{dep}");
    }
    // A primitive-only message has no dependencies.
    assert_eq!(
        Vector3::definition(),
        include_str!("../src/ros/msg/defs/geometry_msgs/msg/Vector3.msg")
    );
    // Service and action parts.
    assert_eq!(
        GripperCommandGoal::definition(),
        format!("GripperCommand command\n\n{D80}\nMSG: control_msgs/GripperCommand\nfloat64 position\nfloat64 max_effort\n")
    );
    assert!(TriggerResponse::definition().starts_with("bool success"));
}

#[test]
fn every_embedded_type_resolves_all_dependencies() {
    let types = rheograsp::ros::definition::known_types();
    assert!(types.len() >= 40, "{}", types.len());
    for t in types {
        assert!(definition(&t).is_some(), "{t}");
    }
    assert!(definition("sensor_msgs/msg/Imu").is_none());
}

#[test]
fn type_hashes_equal_the_published_jazzy_hashes() {
    // Hashes generated by rosidl for ROS 2 (std_msgs/String as `ros2 topic
    // info -v` shows it on Jazzy; the others as rosidl_generator_c writes
    // them into *__description.c).
    assert_eq!(
        std_msgs::String::type_hash(),
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    );
    assert_eq!(
        Time::type_hash(),
        "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"
    );
    assert_eq!(
        Header::type_hash(),
        "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01"
    );
    assert_eq!(
        JointState::type_hash(),
        "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
    );
    // The description of String, as REP 2011 spells it.
    assert_eq!(
        rheograsp::ros::type_hash::type_description_json("std_msgs/msg/String").unwrap(),
        "{\"type_description\": {\"type_name\": \"std_msgs/msg/String\", \"fields\": [{\"name\": \"data\", \"type\": {\"type_id\": 17, \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"\"}}]}, \"referenced_type_descriptions\": []}"
    );
    // Constants, comments and defaults do not count; array kinds do.
    let fields = rheograsp::ros::type_hash::parse_fields(
        "t/msg/T",
        "int32 A=1 # c\nuint8[16] u\nfloat64 x 0\nstring<=8 s\nPoint[<=3] p\ngeometry_msgs/Pose[] q\n",
        "geometry_msgs",
    )
    .unwrap();
    let ids: Vec<(u32, u64, u64, &str)> = fields
        .iter()
        .map(|f| {
            (
                f.type_id,
                f.capacity,
                f.string_capacity,
                f.nested_type_name.as_str(),
            )
        })
        .collect();
    assert_eq!(
        ids,
        [
            (48 + 3, 16, 0, ""),
            (11, 0, 0, ""),
            (21, 0, 8, ""),
            (96 + 1, 3, 0, "geometry_msgs/msg/Point"),
            (144 + 1, 0, 0, "geometry_msgs/msg/Pose"),
        ]
    );
    for t in rheograsp::ros::definition::known_types() {
        let h = rheograsp::ros::type_hash::type_hash(&t).unwrap();
        assert_eq!(h.len(), 7 + 64, "{t}");
    }
}
