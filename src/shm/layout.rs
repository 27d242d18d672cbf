//! The two shared-memory payloads, byte for byte.
//!
//! Both are `#[repr(C)]` and carry an iceoryx2 type name, so a subscriber in
//! another language (the ctypes structures of `launch_scripts/iceoryx2_layout.py`)
//! opens the same service only if it declares the same name, size and
//! alignment. The offsets are fixed by the compile-time asserts at the end of
//! this file; the README table is that list.

use iceoryx2::prelude::ZeroCopySend;

/// Joint capacity of both payloads (entries past `n_joints` are zero).
pub const MAX_JOINTS: usize = 32;
/// Link capacity of [`StateSample::link_wrench`] (links of the URDF that have collisions).
pub const MAX_LINKS: usize = 16;
/// Finite-element node capacity of [`StateSample::node_position`].
pub const MAX_NODES: usize = 16_384;

/// `StateSample::flags` bit 0: set while any link touches the object.
pub const STATE_FLAG_CONTACT: u32 = 1;

/// `CommandSample::mode` 0: `joint_target` are joint positions (m or rad).
pub const COMMAND_MODE_POSITION: u32 = 0;

/// One physics step as seen by a co-located planner (service `<prefix>/state`).
///
/// SI units; poses and wrenches in the world frame `W`. Entries past
/// `n_joints`, `n_links`, `n_nodes` are zero.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("rheograsp::StateSample")]
#[repr(C)]
pub struct StateSample {
    /// Simulation time (ns).
    pub stamp_ns: u64,
    /// Physics step counter (increases by one per step).
    pub seq: u64,
    /// `seq` of the last command applied before this step, 0 if none.
    pub command_seq: u64,
    /// Joints in use, in the order of `/joint_states` (≤ [`MAX_JOINTS`]).
    pub n_joints: u32,
    /// Links in use, in the URDF order of the links that have collisions (≤ [`MAX_LINKS`]).
    pub n_links: u32,
    /// Object nodes in use (≤ [`MAX_NODES`]).
    pub n_nodes: u32,
    /// Bit 0 ([`STATE_FLAG_CONTACT`]): any link touches the object.
    pub flags: u32,
    /// Joint positions (m or rad).
    pub joint_position: [f64; MAX_JOINTS],
    /// Joint velocities (m/s or rad/s).
    pub joint_velocity: [f64; MAX_JOINTS],
    /// Joint efforts (N or N·m).
    pub joint_effort: [f64; MAX_JOINTS],
    /// Per link: force (N) then torque (N·m, about the link origin) the object
    /// exerts on it, world frame.
    pub link_wrench: [[f64; 6]; MAX_LINKS],
    /// What a force plate under the object reads: force (N) then torque (N·m), world frame.
    pub support_wrench: [f64; 6],
    /// Object node positions `p_WN` (m), world frame.
    pub node_position: [[f32; 3]; MAX_NODES],
    /// 1 where the node touches a link, else 0.
    pub node_contact: [u8; MAX_NODES],
}

/// A joint command from a planner (service `<prefix>/command`).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rheograsp::CommandSample")]
#[repr(C)]
pub struct CommandSample {
    /// Sender's time (ns); not interpreted by the node.
    pub stamp_ns: u64,
    /// Strictly increasing per sender, ≥ 1 (0 in a state sample means "no command yet").
    pub seq: u64,
    /// Joints addressed, in the order of `/joint_states`; must equal the node's joint count.
    pub n_joints: u32,
    /// [`COMMAND_MODE_POSITION`] (0): position targets. Other values are rejected.
    pub mode: u32,
    /// Position targets (m or rad); finite.
    pub joint_target: [f64; MAX_JOINTS],
    /// Effort limit per joint (N or N·m), ≥ 0; NaN: the URDF limit.
    pub max_effort: [f64; MAX_JOINTS],
}

impl CommandSample {
    /// A position command with `targets` and the URDF effort limits.
    pub fn position(seq: u64, stamp_ns: u64, targets: &[f64]) -> Self {
        let mut c = Self::zeroed();
        c.seq = seq;
        c.stamp_ns = stamp_ns;
        c.n_joints = targets.len().min(MAX_JOINTS) as u32;
        for (i, &t) in targets.iter().take(MAX_JOINTS).enumerate() {
            c.joint_target[i] = t;
            c.max_effort[i] = f64::NAN;
        }
        c
    }

    /// All fields zero.
    pub fn zeroed() -> Self {
        Self {
            stamp_ns: 0,
            seq: 0,
            n_joints: 0,
            mode: COMMAND_MODE_POSITION,
            joint_target: [0.0; MAX_JOINTS],
            max_effort: [0.0; MAX_JOINTS],
        }
    }
}

/// One row of the layout table: field name, byte offset, byte size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldLayout {
    /// Field name as in the struct.
    pub name: &'static str,
    /// Byte offset from the start of the payload.
    pub offset: usize,
    /// Byte size of the field.
    pub size: usize,
}

fn field_size<T, F>(_field: fn(&T) -> &F) -> usize {
    core::mem::size_of::<F>()
}

macro_rules! layout_of {
    ($t:ty, [$($f:ident),* $(,)?]) => {
        vec![$(FieldLayout {
            name: stringify!($f),
            offset: core::mem::offset_of!($t, $f),
            size: field_size(|s: &$t| &s.$f),
        }),*]
    };
}

/// Fields of [`StateSample`] in declaration order.
pub fn state_layout() -> Vec<FieldLayout> {
    layout_of!(
        StateSample,
        [
            stamp_ns,
            seq,
            command_seq,
            n_joints,
            n_links,
            n_nodes,
            flags,
            joint_position,
            joint_velocity,
            joint_effort,
            link_wrench,
            support_wrench,
            node_position,
            node_contact,
        ]
    )
}

/// Fields of [`CommandSample`] in declaration order.
pub fn command_layout() -> Vec<FieldLayout> {
    layout_of!(
        CommandSample,
        [stamp_ns, seq, n_joints, mode, joint_target, max_effort]
    )
}

/// Byte size of [`StateSample`] (the README table sums to this).
pub const STATE_SAMPLE_SIZE: usize = 214_616;
/// Byte size of [`CommandSample`].
pub const COMMAND_SAMPLE_SIZE: usize = 536;

// The layout the README documents and the Python ctypes mirror declares.
// Any reordering or padding change breaks the build here, not a planner.
const _: () = {
    use core::mem::{align_of, offset_of, size_of};
    assert!(offset_of!(StateSample, stamp_ns) == 0);
    assert!(offset_of!(StateSample, seq) == 8);
    assert!(offset_of!(StateSample, command_seq) == 16);
    assert!(offset_of!(StateSample, n_joints) == 24);
    assert!(offset_of!(StateSample, n_links) == 28);
    assert!(offset_of!(StateSample, n_nodes) == 32);
    assert!(offset_of!(StateSample, flags) == 36);
    assert!(offset_of!(StateSample, joint_position) == 40);
    assert!(offset_of!(StateSample, joint_velocity) == 296);
    assert!(offset_of!(StateSample, joint_effort) == 552);
    assert!(offset_of!(StateSample, link_wrench) == 808);
    assert!(offset_of!(StateSample, support_wrench) == 1576);
    assert!(offset_of!(StateSample, node_position) == 1624);
    assert!(offset_of!(StateSample, node_contact) == 198_232);
    assert!(size_of::<StateSample>() == STATE_SAMPLE_SIZE);
    assert!(align_of::<StateSample>() == 8);

    assert!(offset_of!(CommandSample, stamp_ns) == 0);
    assert!(offset_of!(CommandSample, seq) == 8);
    assert!(offset_of!(CommandSample, n_joints) == 16);
    assert!(offset_of!(CommandSample, mode) == 20);
    assert!(offset_of!(CommandSample, joint_target) == 24);
    assert!(offset_of!(CommandSample, max_effort) == 280);
    assert!(size_of::<CommandSample>() == COMMAND_SAMPLE_SIZE);
    assert!(align_of::<CommandSample>() == 8);
};
