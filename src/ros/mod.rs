//! ROS 2 at the edge of the simulator: the message types of ROS 2 Jazzy
//! ([`msg`]), their CDR encoding ([`encode_cdr`], [`decode_cdr`]), their
//! `ros2msg` definition text as rosbag2 stores it ([`definition`]), ROS 2 bag
//! writing in MCAP ([`bag`]) and the conversion of simulator frames into
//! messages ([`record`]).
//!
//! Every message struct implements [`RosMessage`] (type names, definition
//! text) and `ros2_client::Message` (so it can be published and subscribed
//! with ros2-client as it is). The serde layout of each struct *is* its CDR
//! layout: fields in the order of the `.msg` file, fixed arrays as `[T; N]`,
//! sequences as `Vec<T>`, `uint8[]` as bytes (`serde_bytes`), bounded strings
//! as `String`. The codec is `cdr-encoding`, the one RustDDS (and so
//! ros2-client) uses on the wire, so a bag holds the same bytes a DDS peer
//! receives.

pub mod bag;
pub mod definition;
pub mod msg;
pub mod record;
pub mod scenario;
pub mod type_hash;

use serde::de::DeserializeOwned;
use serde::Serialize;

pub use definition::{definition, definition_text};

/// A ROS 2 interface type (message, or a service request/response or an
/// action goal/result/feedback) with its names.
pub trait RosMessage: Serialize + DeserializeOwned {
    /// Package, e.g. `"sensor_msgs"`.
    const PACKAGE: &'static str;
    /// Interface kind: `"msg"`, `"srv"` or `"action"`.
    const KIND: &'static str;
    /// Name inside the package, e.g. `"JointState"` (`"Trigger_Request"`,
    /// `"GripperCommand_Goal"` for service and action parts).
    const NAME: &'static str;
    /// ROS 2 type name, e.g. `"sensor_msgs/msg/JointState"`, as used by
    /// `ros2 topic` and rosbag2.
    const TYPE_NAME: &'static str;
    /// DDS type name, e.g. `"sensor_msgs::msg::dds_::JointState_"`, as the
    /// rmw layers announce it in discovery.
    const DDS_TYPE_NAME: &'static str;

    /// The `ros2msg` definition text, with its dependencies appended the way
    /// rosbag2 writes MCAP schemas (see [`definition`]).
    fn definition() -> String {
        definition::definition(Self::TYPE_NAME)
            .expect("every RosMessage has its definition embedded (checked by tests/ros_msgs.rs)")
    }

    /// The REP 2011 type hash `RIHS01_…` Jazzy's rmw announces and rosbag2
    /// stores (see [`type_hash`]).
    fn type_hash() -> String {
        type_hash::type_hash(Self::TYPE_NAME)
            .expect("every RosMessage has a parsable definition (checked by tests/ros_msgs.rs)")
    }
}

/// Errors of CDR encoding and decoding.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    /// The payload is shorter than the 4-byte encapsulation header.
    #[error(
        "{type_name}: CDR payload of {len} bytes is shorter than the 4-byte encapsulation header"
    )]
    TooShort { type_name: &'static str, len: usize },
    /// The encapsulation header names a representation other than plain CDR.
    #[error("{type_name}: unsupported CDR representation identifier {id:02x?} (expected 00 00 CDR_BE or 00 01 CDR_LE)")]
    Representation {
        type_name: &'static str,
        id: [u8; 2],
    },
    /// The body does not decode as the message type.
    #[error("{type_name}: CDR body does not decode: {source}")]
    Decode {
        type_name: &'static str,
        source: cdr_encoding::Error,
    },
    /// The message could not be encoded (e.g. a sequence over 2^32 entries).
    #[error("{type_name}: CDR encoding failed: {source}")]
    Encode {
        type_name: &'static str,
        source: cdr_encoding::Error,
    },
}

/// Encapsulation header of little-endian plain CDR (`CDR_LE`, options 0).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Encodes `msg` as DDS and rosbag2 do: the 4-byte encapsulation header
/// `00 01 00 00` (CDR little endian) followed by the CDR body, aligned from
/// the start of the body.
pub fn encode_cdr<M: RosMessage>(msg: &M) -> Result<Vec<u8>, CdrError> {
    let mut out = Vec::with_capacity(64);
    out.extend_from_slice(&CDR_LE_HEADER);
    cdr_encoding::to_writer::<M, byteorder::LittleEndian, _>(&mut out, msg).map_err(|source| {
        CdrError::Encode {
            type_name: M::TYPE_NAME,
            source,
        }
    })?;
    Ok(out)
}

/// Decodes a payload with an encapsulation header (CDR_LE or CDR_BE).
/// Trailing bytes after the message (DDS pads payloads to 4 bytes) are
/// ignored.
pub fn decode_cdr<M: RosMessage>(payload: &[u8]) -> Result<M, CdrError> {
    if payload.len() < 4 {
        return Err(CdrError::TooShort {
            type_name: M::TYPE_NAME,
            len: payload.len(),
        });
    }
    let body = &payload[4..];
    let decoded = match [payload[0], payload[1]] {
        [0x00, 0x01] => cdr_encoding::from_bytes::<M, byteorder::LittleEndian>(body),
        [0x00, 0x00] => cdr_encoding::from_bytes::<M, byteorder::BigEndian>(body),
        id => {
            return Err(CdrError::Representation {
                type_name: M::TYPE_NAME,
                id,
            })
        }
    };
    decoded.map(|(m, _)| m).map_err(|source| CdrError::Decode {
        type_name: M::TYPE_NAME,
        source,
    })
}

/// Implements [`RosMessage`] and `ros2_client::Message` for a type.
macro_rules! ros_interface {
    ($ty:ty, $pkg:literal, $kind:literal, $name:literal) => {
        impl $crate::ros::RosMessage for $ty {
            const PACKAGE: &'static str = $pkg;
            const KIND: &'static str = $kind;
            const NAME: &'static str = $name;
            const TYPE_NAME: &'static str = concat!($pkg, "/", $kind, "/", $name);
            const DDS_TYPE_NAME: &'static str = concat!($pkg, "::", $kind, "::dds_::", $name, "_");
        }
        impl ros2_client::Message for $ty {}
    };
}
pub(crate) use ros_interface;

/// The ros2-client type name of a message (`msg` kind), for
/// `Node::create_topic`.
pub fn message_type_name<M: RosMessage>() -> ros2_client::MessageTypeName {
    ros2_client::MessageTypeName::new(M::PACKAGE, M::NAME)
}
