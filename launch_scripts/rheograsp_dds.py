"""ROS 2 message types and helpers for talking to `rheograsp node` over plain
Eclipse Cyclone DDS (PyPI `cyclonedds`), without a ROS 2 install.

The types are IDL-style dataclasses with the DDS type names the ROS 2 rmw
layers use (`sensor_msgs::msg::dds_::JointState_`), fields in the order of the
ROS 2 Jazzy .msg files. Topics are `rt/<name>`; services and actions use
`rq/<name>Request` and `rr/<name>Reply` with the request header of
rmw_cyclonedds (client id u64 + sequence number i64 in front of the payload),
which is what the node's default `ros.service_mapping = "cyclone"` expects.

Used by launch_scripts/grasp_client.py and by the interop tests
(tests/python/cyclone_peer.py).
"""


import os
import random
import struct
import time
import types
from dataclasses import dataclass, field
from typing import List

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float32, float64, int8, int32, int64, sequence, uint8, uint16, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

# --------------------------------------------------------------------------
# Messages (ROS 2 Jazzy layouts)


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str = ""


@dataclass
class ColorRGBA(IdlStruct, typename="std_msgs::msg::dds_::ColorRGBA_"):
    r: float32 = 0.0
    g: float32 = 0.0
    b: float32 = 0.0
    a: float32 = 0.0


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped] = field(default_factory=list)


@dataclass
class Wrench(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    force: Vector3 = field(default_factory=Vector3)
    torque: Vector3 = field(default_factory=Vector3)


@dataclass
class WrenchStamped(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    header: Header = field(default_factory=Header)
    wrench: Wrench = field(default_factory=Wrench)


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header = field(default_factory=Header)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


@dataclass
class PointField(IdlStruct, typename="sensor_msgs::msg::dds_::PointField_"):
    name: str = ""
    offset: uint32 = 0
    datatype: uint8 = 0
    count: uint32 = 0


@dataclass
class PointCloud2(IdlStruct, typename="sensor_msgs::msg::dds_::PointCloud2_"):
    header: Header = field(default_factory=Header)
    height: uint32 = 0
    width: uint32 = 0
    fields: sequence[PointField] = field(default_factory=list)
    is_bigendian: bool = False
    point_step: uint32 = 0
    row_step: uint32 = 0
    data: sequence[uint8] = field(default_factory=list)
    is_dense: bool = False


@dataclass
class CompressedImage(IdlStruct, typename="sensor_msgs::msg::dds_::CompressedImage_"):
    header: Header = field(default_factory=Header)
    format: str = ""
    data: sequence[uint8] = field(default_factory=list)


@dataclass
class UVCoordinate(IdlStruct, typename="visualization_msgs::msg::dds_::UVCoordinate_"):
    u: float32 = 0.0
    v: float32 = 0.0


@dataclass
class MeshFile(IdlStruct, typename="visualization_msgs::msg::dds_::MeshFile_"):
    filename: str = ""
    data: sequence[uint8] = field(default_factory=list)


@dataclass
class Marker(IdlStruct, typename="visualization_msgs::msg::dds_::Marker_"):
    header: Header = field(default_factory=Header)
    ns: str = ""
    id: int32 = 0
    type: int32 = 0
    action: int32 = 0
    pose: Pose = field(default_factory=Pose)
    scale: Vector3 = field(default_factory=Vector3)
    color: ColorRGBA = field(default_factory=ColorRGBA)
    lifetime: Duration = field(default_factory=Duration)
    frame_locked: bool = False
    points: sequence[Point] = field(default_factory=list)
    colors: sequence[ColorRGBA] = field(default_factory=list)
    texture_resource: str = ""
    texture: CompressedImage = field(default_factory=CompressedImage)
    uv_coordinates: sequence[UVCoordinate] = field(default_factory=list)
    text: str = ""
    mesh_resource: str = ""
    mesh_file: MeshFile = field(default_factory=MeshFile)
    mesh_use_embedded_materials: bool = False


@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time = field(default_factory=Time)


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str = ""
    value: str = ""


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: uint8 = 0
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: sequence[KeyValue] = field(default_factory=list)


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header = field(default_factory=Header)
    status: sequence[DiagnosticStatus] = field(default_factory=list)


@dataclass
class JointTrajectoryPoint(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectoryPoint_"):
    positions: sequence[float64] = field(default_factory=list)
    velocities: sequence[float64] = field(default_factory=list)
    accelerations: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)
    time_from_start: Duration = field(default_factory=Duration)


@dataclass
class JointTrajectory(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectory_"):
    header: Header = field(default_factory=Header)
    joint_names: sequence[str] = field(default_factory=list)
    points: sequence[JointTrajectoryPoint] = field(default_factory=list)


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class MultiDOFJointTrajectoryPoint(IdlStruct, typename="trajectory_msgs::msg::dds_::MultiDOFJointTrajectoryPoint_"):
    transforms: sequence[Transform] = field(default_factory=list)
    velocities: sequence[Twist] = field(default_factory=list)
    accelerations: sequence[Twist] = field(default_factory=list)
    time_from_start: Duration = field(default_factory=Duration)


@dataclass
class MultiDOFJointTrajectory(IdlStruct, typename="trajectory_msgs::msg::dds_::MultiDOFJointTrajectory_"):
    header: Header = field(default_factory=Header)
    joint_names: sequence[str] = field(default_factory=list)
    points: sequence[MultiDOFJointTrajectoryPoint] = field(default_factory=list)


# --- actions and services --------------------------------------------------


@dataclass
class UUID(IdlStruct, typename="unique_identifier_msgs::msg::dds_::UUID_"):
    uuid: array[uint8, 16] = field(default_factory=lambda: [0] * 16)


@dataclass
class GoalInfo(IdlStruct, typename="action_msgs::msg::dds_::GoalInfo_"):
    goal_id: UUID = field(default_factory=UUID)
    stamp: Time = field(default_factory=Time)


@dataclass
class GoalStatus(IdlStruct, typename="action_msgs::msg::dds_::GoalStatus_"):
    goal_info: GoalInfo = field(default_factory=GoalInfo)
    status: int8 = 0


@dataclass
class GoalStatusArray(IdlStruct, typename="action_msgs::msg::dds_::GoalStatusArray_"):
    status_list: sequence[GoalStatus] = field(default_factory=list)


STATUS_NAMES = {0: "UNKNOWN", 1: "ACCEPTED", 2: "EXECUTING", 3: "CANCELING", 4: "SUCCEEDED", 5: "CANCELED", 6: "ABORTED"}


@dataclass
class GripperCommand(IdlStruct, typename="control_msgs::msg::dds_::GripperCommand_"):
    position: float64 = 0.0
    max_effort: float64 = 0.0


@dataclass
class GripperCommand_Goal(IdlStruct, typename="control_msgs::action::dds_::GripperCommand_Goal_"):
    command: GripperCommand = field(default_factory=GripperCommand)


@dataclass
class GripperCommand_Result(IdlStruct, typename="control_msgs::action::dds_::GripperCommand_Result_"):
    position: float64 = 0.0
    effort: float64 = 0.0
    stalled: bool = False
    reached_goal: bool = False


@dataclass
class GripperCommand_Feedback(IdlStruct, typename="control_msgs::action::dds_::GripperCommand_Feedback_"):
    position: float64 = 0.0
    effort: float64 = 0.0
    stalled: bool = False
    reached_goal: bool = False


@dataclass
class JointTolerance(IdlStruct, typename="control_msgs::msg::dds_::JointTolerance_"):
    name: str = ""
    position: float64 = 0.0
    velocity: float64 = 0.0
    acceleration: float64 = 0.0


@dataclass
class JointComponentTolerance(IdlStruct, typename="control_msgs::msg::dds_::JointComponentTolerance_"):
    joint_name: str = ""
    component: uint16 = 0
    position: float64 = 0.0
    velocity: float64 = 0.0
    acceleration: float64 = 0.0


@dataclass
class FollowJointTrajectory_Goal(IdlStruct, typename="control_msgs::action::dds_::FollowJointTrajectory_Goal_"):
    trajectory: JointTrajectory = field(default_factory=JointTrajectory)
    multi_dof_trajectory: MultiDOFJointTrajectory = field(default_factory=MultiDOFJointTrajectory)
    path_tolerance: sequence[JointTolerance] = field(default_factory=list)
    component_path_tolerance: sequence[JointComponentTolerance] = field(default_factory=list)
    goal_tolerance: sequence[JointTolerance] = field(default_factory=list)
    component_goal_tolerance: sequence[JointComponentTolerance] = field(default_factory=list)
    goal_time_tolerance: Duration = field(default_factory=Duration)


@dataclass
class FollowJointTrajectory_Result(IdlStruct, typename="control_msgs::action::dds_::FollowJointTrajectory_Result_"):
    error_code: int32 = 0
    error_string: str = ""


@dataclass
class FollowJointTrajectory_Feedback(IdlStruct, typename="control_msgs::action::dds_::FollowJointTrajectory_Feedback_"):
    header: Header = field(default_factory=Header)
    joint_names: sequence[str] = field(default_factory=list)
    desired: JointTrajectoryPoint = field(default_factory=JointTrajectoryPoint)
    actual: JointTrajectoryPoint = field(default_factory=JointTrajectoryPoint)
    error: JointTrajectoryPoint = field(default_factory=JointTrajectoryPoint)
    multi_dof_joint_names: sequence[str] = field(default_factory=list)
    multi_dof_desired: MultiDOFJointTrajectoryPoint = field(default_factory=MultiDOFJointTrajectoryPoint)
    multi_dof_actual: MultiDOFJointTrajectoryPoint = field(default_factory=MultiDOFJointTrajectoryPoint)
    multi_dof_error: MultiDOFJointTrajectoryPoint = field(default_factory=MultiDOFJointTrajectoryPoint)


# Service request/reply payloads depend on the service mapping: rmw_cyclonedds
# ("cyclone", the node's default) puts {uint64 client id; int64 sequence
# number} in front of every request and reply; the "enhanced" mapping
# (rmw_fastrtps) carries the request id out of band (the sample identity) and
# the payload is the bare message. One function builds both variants, for
# services and for the two services of an action.

MAPPINGS = ("cyclone", "enhanced")
_HEADER = [("client_guid", uint64, int), ("sequence_number", int64, int)]


def _struct(typename: str, fields):
    """A Cyclone IDL dataclass named `typename` with `fields` = [(name, type, default factory)]."""

    def body(ns):
        ns["__annotations__"] = {name: typ for name, typ, _ in fields}
        for name, _, default in fields:
            ns[name] = field(default_factory=default)

    return dataclass(types.new_class(typename.split("::")[-1], (IdlStruct,), {"typename": typename}, body))


def service_types(typename: str, request_fields, response_fields, mapping: str = "cyclone"):
    """(request, reply) DDS types of service `typename` (e.g.
    "std_srvs::srv::dds_::Trigger") with these message fields
    ([(name, type, default factory)]), for `mapping`."""
    if mapping not in MAPPINGS:
        raise ValueError(f"service mapping {mapping!r}: expected one of {MAPPINGS}")
    header = _HEADER if mapping == "cyclone" else []
    return (_struct(typename + "_Request_", header + list(request_fields)),
            _struct(typename + "_Response_", header + list(response_fields)))


def trigger_types(mapping: str = "cyclone"):
    """std_srvs/srv/Trigger (request, reply)."""
    return service_types("std_srvs::srv::dds_::Trigger", [("structure_needs_at_least_one_member", uint8, int)],
                         [("success", bool, bool), ("message", str, str)], mapping)


class ActionTypes:
    """The DDS types of action `package/action/<action>` for `mapping`:
    send_goal and get_result (request, reply) pairs and the feedback message."""

    def __init__(self, package: str, action: str, goal_cls, result_cls, feedback_cls, mapping: str = "cyclone"):
        base = f"{package}::action::dds_::{action}"
        self.goal_cls = goal_cls
        self.send_goal = service_types(base + "_SendGoal", [("goal_id", UUID, UUID), ("goal", goal_cls, goal_cls)],
                                       [("accepted", bool, bool), ("stamp", Time, Time)], mapping)
        self.get_result = service_types(base + "_GetResult", [("goal_id", UUID, UUID)],
                                        [("status", int8, int), ("result", result_cls, result_cls)], mapping)
        self.feedback = _struct(base + "_FeedbackMessage_",
                                [("goal_id", UUID, UUID), ("feedback", feedback_cls, feedback_cls)])


def gripper_command_types(mapping: str = "cyclone") -> ActionTypes:
    return ActionTypes("control_msgs", "GripperCommand", GripperCommand_Goal, GripperCommand_Result,
                       GripperCommand_Feedback, mapping)


def follow_joint_trajectory_types(mapping: str = "cyclone") -> ActionTypes:
    return ActionTypes("control_msgs", "FollowJointTrajectory", FollowJointTrajectory_Goal,
                       FollowJointTrajectory_Result, FollowJointTrajectory_Feedback, mapping)


# --------------------------------------------------------------------------
# QoS as the node offers it (see the README's topic table)

XCDR1 = Policy.DataRepresentation(use_cdrv0_representation=True)


def qos_default(depth: int = 10) -> Qos:
    return Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile,
               Policy.History.KeepLast(depth), XCDR1)


def qos_latched() -> Qos:
    return Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.TransientLocal,
               Policy.History.KeepLast(1), XCDR1)


def qos_sensor() -> Qos:
    return Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile, Policy.History.KeepLast(5), XCDR1)


def stamp_ns(t: Time) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


def now_time() -> Time:
    ns = time.time_ns()
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def decode_cloud(msg: PointCloud2):
    """[(x, y, z, contact)] of /rheograsp/nodes."""
    offs = {f.name: f.offset for f in msg.fields}
    raw = bytes(msg.data)
    out = []
    for k in range(msg.width * msg.height):
        o = k * msg.point_step
        x, y, z = (struct.unpack_from("<f", raw, o + offs[c])[0] for c in "xyz")
        out.append((x, y, z, raw[o + offs["contact"]]))
    return out


class Peer:
    """A DDS participant with readers/writers on the node's topics, in the
    node's namespace (`ns` "/" or "/robot1"), using the node's service
    mapping (`mapping`, "cyclone" by default)."""

    def __init__(self, domain_id: int | None = None, ns: str = "/", mapping: str = "cyclone"):
        if domain_id is None:
            domain_id = int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
        if mapping not in MAPPINGS:
            raise ValueError(f"service mapping {mapping!r}: expected one of {MAPPINGS}")
        self.dp = DomainParticipant(domain_id)
        self.ns = "" if ns == "/" else ns.rstrip("/")
        self.mapping = mapping
        self._topics = {}
        # rmw_cyclonedds client id: any 8 bytes unique per client
        self.client_guid = random.getrandbits(63)
        self._seq = 0

    def name(self, relative: str) -> str:
        return relative if relative.startswith("/") else f"{self.ns}/{relative}"

    def topic(self, prefix: str, name: str, typ):
        full = f"{prefix}{self.name(name)}"
        key = (full, typ)
        if key not in self._topics:
            self._topics[key] = Topic(self.dp, full, typ)
        return self._topics[key]

    def reader(self, name: str, typ, qos: Qos | None = None) -> DataReader:
        return DataReader(self.dp, self.topic("rt", name, typ), qos=qos or qos_default())

    def writer(self, name: str, typ, qos: Qos | None = None) -> DataWriter:
        return DataWriter(self.dp, self.topic("rt", name, typ), qos=qos or qos_default())

    def service(self, name: str, req_t, resp_t):
        """(request writer, reply reader) of service `name`."""
        w = DataWriter(self.dp, self.topic("rq", name + "Request", req_t), qos=qos_default())
        r = DataReader(self.dp, self.topic("rr", name + "Reply", resp_t), qos=qos_default())
        return w, r

    def trigger(self, name: str):
        """(request writer, reply reader, request type) of std_srvs/srv/Trigger service `name`."""
        req_t, resp_t = trigger_types(self.mapping)
        return (*self.service(name, req_t, resp_t), req_t)

    def next_seq(self) -> int:
        self._seq += 1
        return self._seq

    @staticmethod
    def wait_matched(endpoints, timeout: float = 20.0) -> None:
        t_end = time.monotonic() + timeout
        for e in endpoints:
            get = e.get_matched_subscriptions if isinstance(e, DataWriter) else e.get_matched_publications
            while not get():
                if time.monotonic() > t_end:
                    raise TimeoutError(f"no match for {e.topic.name} within {timeout} s")
                time.sleep(0.02)

    def call(self, writer, reader, request, timeout: float = 10.0):
        """Send a request and wait for its reply. With the cyclone mapping
        the header is filled here and the reply carrying it is returned;
        with the enhanced mapping the request id travels out of band (which
        Cyclone's Python API does not expose), so the first reply is taken:
        one request in flight per reader."""
        cyclone = self.mapping == "cyclone"
        if cyclone:
            request.client_guid = self.client_guid
            request.sequence_number = self.next_seq()
        else:
            reader.take(N=1000)  # stale replies
        writer.write(request)
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            for rep in reader.take(N=16):
                if not cyclone or (rep.client_guid == request.client_guid
                                   and rep.sequence_number == request.sequence_number):
                    return rep
            time.sleep(0.002)
        raise TimeoutError(f"no reply on {reader.topic.name} within {timeout} s")


class ActionClient:
    """A client of action `name` (e.g. "rheograsp/gripper_cmd") with the
    types of `types` (an ActionTypes)."""

    def __init__(self, peer: Peer, name: str, types: ActionTypes):
        self.peer = peer
        self.types = types
        base = f"{name}/_action/"
        self.goal_w, self.goal_r = peer.service(base + "send_goal", *types.send_goal)
        self.res_w, self.res_r = peer.service(base + "get_result", *types.get_result)
        self.feedback = peer.reader(base + "feedback", types.feedback, qos_default(10000))
        self.status = peer.reader(base + "status", GoalStatusArray, qos_latched())

    def wait_ready(self, timeout: float = 20.0) -> None:
        Peer.wait_matched([self.goal_w, self.goal_r, self.res_w, self.res_r, self.feedback], timeout)

    def send_goal(self, goal):
        """Send `goal` (a *_Goal message); returns (accepted, goal id)."""
        goal_id = UUID(uuid=[random.getrandbits(8) for _ in range(16)])
        req_t = self.types.send_goal[0]
        resp = self.peer.call(self.goal_w, self.goal_r, req_t(goal_id=goal_id, goal=goal))
        return resp.accepted, goal_id

    def get_result(self, goal_id, timeout: float = 30.0):
        """Wait for the result; returns (status name, result, [feedback])."""
        req_t = self.types.get_result[0]
        res = self.peer.call(self.res_w, self.res_r, req_t(goal_id=goal_id), timeout)
        feedback = [m.feedback for m in self.feedback.take(N=100000) if list(m.goal_id.uuid) == list(goal_id.uuid)]
        return STATUS_NAMES.get(res.status, str(res.status)), res.result, feedback

    def run(self, goal, timeout: float = 30.0):
        """Send a goal, collect feedback until the result; returns
        (accepted, status name, result, [feedback])."""
        accepted, goal_id = self.send_goal(goal)
        if not accepted:
            return False, None, None, []
        return (True, *self.get_result(goal_id, timeout))


class GripperClient(ActionClient):
    """control_msgs/action/GripperCommand client of `<ns>/rheograsp/gripper_cmd`."""

    def __init__(self, peer: Peer, action: str = "rheograsp/gripper_cmd"):
        super().__init__(peer, action, gripper_command_types(peer.mapping))

    def run(self, position: float, max_effort: float, timeout: float = 30.0):
        goal = GripperCommand_Goal(command=GripperCommand(position=position, max_effort=max_effort))
        return super().run(goal, timeout)


class TrajectoryClient(ActionClient):
    """control_msgs/action/FollowJointTrajectory client of
    `<ns>/rheograsp/follow_joint_trajectory` (the interface MoveIt drives)."""

    def __init__(self, peer: Peer, action: str = "rheograsp/follow_joint_trajectory"):
        super().__init__(peer, action, follow_joint_trajectory_types(peer.mapping))


def duration_of(seconds: float) -> Duration:
    ns = round(seconds * 1e9)
    return Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def time_of_ns(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def trajectory(joint_names, points, start_ns: int = 0) -> JointTrajectory:
    """A JointTrajectory from [(time_from_start s, positions[, velocities])];
    `start_ns` 0 = start on receipt."""
    pts = [JointTrajectoryPoint(positions=list(p[1]), velocities=list(p[2]) if len(p) > 2 else [],
                                time_from_start=duration_of(p[0])) for p in points]
    return JointTrajectory(header=Header(stamp=time_of_ns(start_ns)), joint_names=list(joint_names), points=pts)
