"""ctypes mirrors of rheograsp's iceoryx2 payloads (src/shm/layout.rs).

Field order, types and capacities must match the Rust `#[repr(C)]` structs
byte for byte; iceoryx2 checks the type name, size and alignment when a
service is opened. `cargo test --test shm_python` compares these offsets with
the Rust ones.
"""

import ctypes
import time

import iceoryx2 as iox2

MAX_JOINTS = 32
MAX_LINKS = 16
MAX_NODES = 16384
STATE_FLAG_CONTACT = 1
COMMAND_MODE_POSITION = 0


class StateSample(ctypes.Structure):
    """One physics step (service `<prefix>/state`)."""

    _fields_ = [
        ("stamp_ns", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("command_seq", ctypes.c_uint64),
        ("n_joints", ctypes.c_uint32),
        ("n_links", ctypes.c_uint32),
        ("n_nodes", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("joint_position", ctypes.c_double * MAX_JOINTS),
        ("joint_velocity", ctypes.c_double * MAX_JOINTS),
        ("joint_effort", ctypes.c_double * MAX_JOINTS),
        ("link_wrench", (ctypes.c_double * 6) * MAX_LINKS),
        ("support_wrench", ctypes.c_double * 6),
        ("node_position", (ctypes.c_float * 3) * MAX_NODES),
        ("node_contact", ctypes.c_uint8 * MAX_NODES),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as `#[type_name]` in Rust."""
        return "rheograsp::StateSample"


class CommandSample(ctypes.Structure):
    """A joint command (service `<prefix>/command`)."""

    _fields_ = [
        ("stamp_ns", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("n_joints", ctypes.c_uint32),
        ("mode", ctypes.c_uint32),
        ("joint_target", ctypes.c_double * MAX_JOINTS),
        ("max_effort", ctypes.c_double * MAX_JOINTS),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, as `#[type_name]` in Rust."""
        return "rheograsp::CommandSample"


def layout(struct) -> list:
    """[(field, offset, size)] of a ctypes structure, in declaration order."""
    return [
        (name, getattr(struct, name).offset, getattr(struct, name).size)
        for name, _ in struct._fields_
    ]


def make_node(name: str):
    """An iceoryx2 IPC node; signals are left to Python (Ctrl-C raises KeyboardInterrupt)."""
    return (
        iox2.NodeBuilder.new()
        .name(iox2.NodeName.new(name))
        .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        .create(iox2.ServiceType.Ipc)
    )


def open_retrying(open_fn, what: str, timeout_s: float):
    """Calls `open_fn` until it succeeds or `timeout_s` passes (the node may start later)."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return open_fn()
        except Exception as e:  # iceoryx2 raises its own *OpenError types
            if time.monotonic() >= deadline:
                raise SystemExit(
                    f"error: cannot open iceoryx2 service {what!r} within {timeout_s} s "
                    f"(is `rheograsp node` running with this prefix?): {e!r}"
                ) from None
            time.sleep(0.01)


def open_state(node, prefix: str, buffer: int, timeout_s: float):
    """(subscriber, listener) of `<prefix>/state` and `<prefix>/state/event`."""
    state = open_retrying(
        lambda: node.service_builder(iox2.ServiceName.new(f"{prefix}/state"))
        .publish_subscribe(StateSample)
        .open(),
        f"{prefix}/state",
        timeout_s,
    )
    event = open_retrying(
        lambda: node.service_builder(iox2.ServiceName.new(f"{prefix}/state/event"))
        .event()
        .open(),
        f"{prefix}/state/event",
        timeout_s,
    )
    subscriber = state.subscriber_builder().buffer_size(buffer).create()
    listener = event.listener_builder().create()
    return subscriber, listener


def open_command(node, prefix: str, timeout_s: float):
    """(service, publisher) of `<prefix>/command`."""
    service = open_retrying(
        lambda: node.service_builder(iox2.ServiceName.new(f"{prefix}/command"))
        .publish_subscribe(CommandSample)
        .open(),
        f"{prefix}/command",
        timeout_s,
    )
    return service, service.publisher_builder().create()
