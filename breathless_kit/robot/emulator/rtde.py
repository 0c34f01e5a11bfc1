"""RTDE wire format: message framing, the variable type table and recipes.

Every RTDE message is ``>HB`` (total size including the 3-byte header, type byte)
followed by a payload. Recipes are set up by the client, one per ``O``/``I``
message, and each gets a precomputed :class:`struct.Struct` so packing a data
package at 500 Hz is one call.
"""
from __future__ import annotations

import re
import struct
from dataclasses import dataclass, field

HEADER = struct.Struct(">HB")

REQUEST_PROTOCOL_VERSION = ord("V")
GET_URCONTROL_VERSION = ord("v")
TEXT_MESSAGE = ord("M")
DATA_PACKAGE = ord("U")
SETUP_OUTPUTS = ord("O")
SETUP_INPUTS = ord("I")
START = ord("S")
PAUSE = ord("P")

MESSAGE_NAMES = {
    REQUEST_PROTOCOL_VERSION: "request_protocol_version",
    GET_URCONTROL_VERSION: "get_urcontrol_version",
    TEXT_MESSAGE: "text_message",
    DATA_PACKAGE: "data_package",
    SETUP_OUTPUTS: "setup_outputs",
    SETUP_INPUTS: "setup_inputs",
    START: "start",
    PAUSE: "pause",
}

# struct format of each RTDE type (big-endian is added when a recipe is compiled)
TYPE_FORMATS = {
    "BOOL": "?",
    "UINT8": "B",
    "UINT32": "I",
    "UINT64": "Q",
    "INT32": "i",
    "DOUBLE": "d",
    "VECTOR3D": "3d",
    "VECTOR6D": "6d",
    "VECTOR6INT32": "6i",
    "VECTOR6UINT32": "6I",
}
TYPE_WIDTH = {"VECTOR3D": 3, "VECTOR6D": 6, "VECTOR6INT32": 6, "VECTOR6UINT32": 6}

_OUTPUT_TYPES = {
    "timestamp": "DOUBLE",
    "actual_execution_time": "DOUBLE",
    "robot_mode": "INT32",
    "safety_mode": "INT32",
    "safety_status": "INT32",
    "joint_mode": "VECTOR6INT32",
    "actual_tool_accelerometer": "VECTOR3D",
    "elbow_position": "VECTOR3D",
    "elbow_velocity": "VECTOR3D",
    "payload_cog": "VECTOR3D",
    "payload_inertia": "VECTOR6D",
    "actual_digital_input_bits": "UINT64",
    "actual_digital_output_bits": "UINT64",
    "runtime_state": "UINT32",
    "robot_status_bits": "UINT32",
    "safety_status_bits": "UINT32",
    "analog_io_types": "UINT32",
    "euromap67_input_bits": "UINT32",
    "euromap67_output_bits": "UINT32",
    "tool_mode": "UINT32",
    "tool_analog_input_types": "UINT32",
    "tool_output_voltage": "INT32",
    "script_control_line": "UINT32",
    "output_bit_registers0_to_31": "UINT32",
    "output_bit_registers32_to_63": "UINT32",
    "input_bit_registers0_to_31": "UINT32",
    "input_bit_registers32_to_63": "UINT32",
    "tool_output_mode": "UINT8",
    "tool_digital_output0_mode": "UINT8",
    "tool_digital_output1_mode": "UINT8",
}
_VECTOR6D_OUTPUTS = {
    "target_q", "target_qd", "target_qdd", "target_current", "target_moment",
    "actual_q", "actual_qd", "actual_qdd", "actual_current", "actual_current_as_torque",
    "actual_moment", "joint_control_output", "actual_TCP_pose", "actual_TCP_speed",
    "actual_TCP_force", "target_TCP_pose", "target_TCP_speed", "joint_temperatures",
    "actual_joint_voltage", "ft_raw_wrench", "joint_position_deviation_ratio",
}
_DOUBLE_OUTPUTS = {
    "speed_scaling", "target_speed_fraction", "actual_momentum", "actual_main_voltage",
    "actual_robot_voltage", "actual_robot_current", "standard_analog_input0",
    "standard_analog_input1", "standard_analog_output0", "standard_analog_output1",
    "io_current", "euromap67_24V_voltage", "euromap67_24V_current", "tool_analog_input0",
    "tool_analog_input1", "tool_output_current", "tool_temperature", "tcp_force_scalar",
    "payload",
}
_INPUT_TYPES = {
    "speed_slider_mask": "UINT32",
    "speed_slider_fraction": "DOUBLE",
    "standard_digital_output_mask": "UINT8",
    "standard_digital_output": "UINT8",
    "configurable_digital_output_mask": "UINT8",
    "configurable_digital_output": "UINT8",
    "tool_digital_output_mask": "UINT8",
    "tool_digital_output": "UINT8",
    "standard_analog_output_mask": "UINT8",
    "standard_analog_output_type": "UINT8",
    "standard_analog_output_0": "DOUBLE",
    "standard_analog_output_1": "DOUBLE",
    "input_bit_registers0_to_31": "UINT32",
    "input_bit_registers32_to_63": "UINT32",
    "external_force_torque": "VECTOR6D",
}
_REGISTER = re.compile(r"^(input|output)_(bit|int|double)_register_(\d+)$")
_REGISTER_TYPES = {"bit": "BOOL", "int": "INT32", "double": "DOUBLE"}
REGISTER_LIMITS = {"bit": (64, 127), "int": (0, 47), "double": (0, 47)}


def register_type(name: str) -> str | None:
    """Type of ``{input,output}_{bit,int,double}_register_N``, or None if not a register."""
    m = _REGISTER.match(name)
    if not m:
        return None
    kind, index = m.group(2), int(m.group(3))
    lo, hi = REGISTER_LIMITS[kind]
    return _REGISTER_TYPES[kind] if lo <= index <= hi else None


def output_type(name: str) -> str:
    """RTDE type of an output variable, or ``"NOT_FOUND"``."""
    if name in _OUTPUT_TYPES:
        return _OUTPUT_TYPES[name]
    if name in _VECTOR6D_OUTPUTS:
        return "VECTOR6D"
    if name in _DOUBLE_OUTPUTS:
        return "DOUBLE"
    return register_type(name) or "NOT_FOUND"


def input_type(name: str) -> str:
    """RTDE type of an input variable, or ``"NOT_FOUND"`` (only input registers and IO)."""
    if name in _INPUT_TYPES:
        return _INPUT_TYPES[name]
    if name.startswith("input_"):
        return register_type(name) or "NOT_FOUND"
    return "NOT_FOUND"


def compile_format(types) -> struct.Struct:
    """Big-endian struct for a recipe id (uint8) followed by fields of ``types``."""
    return struct.Struct(">B" + "".join(TYPE_FORMATS[t] for t in types))


@dataclass
class Recipe:
    """One recipe set up by a client: id, variable names, their types and the packer."""

    id: int
    names: list[str]
    types: list[str]
    frequency: float = 0.0
    fmt: struct.Struct = field(init=False)

    def __post_init__(self):
        self.fmt = compile_format(self.types) if "NOT_FOUND" not in self.types else None

    @property
    def valid(self) -> bool:
        return self.fmt is not None

    def pack(self, values) -> bytes:
        """A full ``U`` message for this recipe from a flat sequence of field values."""
        body = self.fmt.pack(self.id, *values)
        return HEADER.pack(len(body) + 3, DATA_PACKAGE) + body

    def unpack(self, payload: bytes) -> dict:
        """Decode a ``U`` payload (recipe id included) into {name: value or tuple}."""
        flat = self.fmt.unpack(payload)
        out, i = {}, 1
        for name, kind in zip(self.names, self.types):
            n = TYPE_WIDTH.get(kind, 1)
            out[name] = flat[i] if n == 1 else flat[i:i + n]
            i += n
        return out


def message(kind: int, payload: bytes = b"") -> bytes:
    """A framed RTDE message of type ``kind`` (an ord of a letter)."""
    return HEADER.pack(len(payload) + 3, kind) + payload


def split_frames(buffer: bytes):
    """Split received bytes into complete messages.

    Returns ``(frames, rest, error)``: frames is a list of ``(type, payload)``,
    rest the incomplete tail to keep, and error a message when the stream is
    malformed (a size under 3: the connection should be dropped).
    """
    frames, pos, n = [], 0, len(buffer)
    while n - pos >= 3:
        size, kind = HEADER.unpack_from(buffer, pos)
        if size < 3:
            return frames, b"", f"bad RTDE frame size {size}"
        if n - pos < size:
            break
        frames.append((kind, bytes(buffer[pos + 3:pos + size])))
        pos += size
    return frames, bytes(buffer[pos:]), None


def parse_setup_outputs(payload: bytes) -> tuple[float, list[str]]:
    """Frequency (Hz) and variable names from an ``O`` payload (protocol 2)."""
    if len(payload) < 8:
        raise ValueError("setup outputs payload shorter than its frequency")
    (frequency,) = struct.unpack_from(">d", payload)
    return frequency, _names(payload[8:])


def parse_setup_inputs(payload: bytes) -> list[str]:
    """Variable names from an ``I`` payload."""
    return _names(payload)


def _names(raw: bytes) -> list[str]:
    text = raw.decode("ascii", errors="replace").strip("\x00 \r\n")
    return [n.strip() for n in text.split(",") if n.strip()]
