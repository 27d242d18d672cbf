"""Prints the ctypes layout of the iceoryx2 payloads as JSON (for tests/shm_python.rs)."""

import ctypes
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "launch_scripts"))

import iceoryx2_layout as L  # noqa: E402

print(json.dumps({
    name: {
        "type_name": s.type_name(),
        "size": ctypes.sizeof(s),
        "align": ctypes.alignment(s),
        "fields": L.layout(s),
    }
    for name, s in (("state", L.StateSample), ("command", L.CommandSample))
}))
