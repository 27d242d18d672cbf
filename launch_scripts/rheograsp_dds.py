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


# rmw_cyclonedds puts {uint64 client guid; int64 sequence number} in front of
# every request and reply payload; modelled here as two leading members.


@dataclass
class GripperCommand_SendGoal_Request(IdlStruct, typename="control_msgs::action::dds_::GripperCommand_SendGoal_Request_"):
    client_guid: uint64 = 0
    sequence_number: int64 = 0
    goal_id: UUID = field(default_factory=UUID)
    goal: GripperCommand_Goal = field(default_factory=GripperCommand_Goal)


@dataclass
class SendGoal_Response(IdlStruct, typename="control_msgs::action::dds_::GripperCommand_SendGoal_Response_"):
    client_guid: uint64 = 0
    sequence_number: int64 = 0
    accepted: bool = False
    stamp: Time = field(default_factory=Time)


@dataclass
class GripperCommand_GetResult_Request(IdlStruct, typename="control_msgs::action::dds_::GripperCommand_GetResult_Request_"):
    client_guid: uint64 = 0
    sequence_number: int64 = 0
    goal_id: UUID = field(default_factory=UUID)


@dataclass
class GripperCommand_GetResult_Response(IdlStruct, typename="control_msgs::action::dds_::GripperCommand_GetResult_Response_"):
    client_guid: uint64 = 0
    sequence_number: int64 = 0
    status: int8 = 0
    result: GripperCommand_Result = field(default_factory=GripperCommand_Result)


@dataclass
class GripperCommand_FeedbackMessage(IdlStruct, typename="control_msgs::action::dds_::GripperCommand_FeedbackMessage_"):
    goal_id: UUID = field(default_factory=UUID)
    feedback: GripperCommand_Feedback = field(default_factory=GripperCommand_Feedback)


@dataclass
class Trigger_Request(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Request_"):
    client_guid: uint64 = 0
    sequence_number: int64 = 0
    structure_needs_at_least_one_member: uint8 = 0


@dataclass
class Trigger_Response(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Response_"):
    client_guid: uint64 = 0
    sequence_number: int64 = 0
    success: bool = False
    message: str = ""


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
    node's namespace (`ns` "/" or "/robot1")."""

    def __init__(self, domain_id: int | None = None, ns: str = "/"):
        if domain_id is None:
            domain_id = int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
        self.dp = DomainParticipant(domain_id)
        self.ns = "" if ns == "/" else ns.rstrip("/")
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
        """Send a request (its header filled here) and wait for the reply
        carrying the same header."""
        request.client_guid = self.client_guid
        request.sequence_number = self.next_seq()
        writer.write(request)
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            for rep in reader.take(N=16):
                if rep.client_guid == request.client_guid and rep.sequence_number == request.sequence_number:
                    return rep
            time.sleep(0.002)
        raise TimeoutError(f"no reply on {reader.topic.name} within {timeout} s")


class GripperClient:
    """control_msgs/action/GripperCommand client of `<ns>/rheograsp/gripper_cmd`."""

    def __init__(self, peer: Peer, action: str = "rheograsp/gripper_cmd"):
        self.peer = peer
        base = f"{action}/_action/"
        self.goal_w, self.goal_r = peer.service(base + "send_goal", GripperCommand_SendGoal_Request, SendGoal_Response)
        self.res_w, self.res_r = peer.service(base + "get_result", GripperCommand_GetResult_Request,
                                              GripperCommand_GetResult_Response)
        self.feedback = peer.reader(base + "feedback", GripperCommand_FeedbackMessage, qos_default(10000))
        self.status = peer.reader(base + "status", GoalStatusArray, qos_latched())

    def wait_ready(self, timeout: float = 20.0) -> None:
        Peer.wait_matched([self.goal_w, self.goal_r, self.res_w, self.res_r, self.feedback], timeout)

    def run(self, position: float, max_effort: float, timeout: float = 30.0):
        """Send a goal, collect feedback until the result; returns
        (accepted, status name, result, [feedback])."""
        goal_id = UUID(uuid=[random.getrandbits(8) for _ in range(16)])
        req = GripperCommand_SendGoal_Request(goal_id=goal_id, goal=GripperCommand_Goal(
            command=GripperCommand(position=position, max_effort=max_effort)))
        resp = self.peer.call(self.goal_w, self.goal_r, req)
        if not resp.accepted:
            return False, None, None, []
        res = self.peer.call(self.res_w, self.res_r, GripperCommand_GetResult_Request(goal_id=goal_id), timeout)
        feedback = [m.feedback for m in self.feedback.take(N=100000) if list(m.goal_id.uuid) == list(goal_id.uuid)]
        return True, STATUS_NAMES.get(res.status, str(res.status)), res.result, feedback
