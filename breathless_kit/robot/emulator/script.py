"""The control script that ``RTDEControlInterface`` uploads, and its command set.

ur_rtde 1.6.5 writes one program ``def rtde_control(): … end``. Its header holds
the register offsets: the number on the line after
``global reg_offset_int = # int register offset`` (0, or 24 with
``FLAG_UPPER_RANGE_REGISTERS``). Commands arrive in ``input_int_register_0``
(plus the offset), arguments in the input registers listed in :data:`COMMANDS`
(relative indices, as the script reads them).
"""
from __future__ import annotations

import re
from dataclasses import dataclass

_OFFSET_INT = re.compile(r"reg_offset_int\s*=\s*#[^\n]*offset\s*\n\s*(\d+)")
_OFFSET_FLOAT = re.compile(r"reg_offset_float\s*=\s*#[^\n]*offset\s*\n\s*(\d+)")
_PROGRAM = re.compile(r"^def\s+(\w+)\s*\(\s*\)\s*:", re.MULTILINE)


@dataclass(frozen=True)
class Program:
    """A program received on a script port."""

    name: str | None
    """Name of the first ``def NAME():``, None for bare script lines."""
    int_offset: int = 0
    float_offset: int = 0
    text: str = ""

    @property
    def is_rtde_control(self) -> bool:
        return self.name == "rtde_control"

    @property
    def upper_range(self) -> bool:
        """True when the client asked for FLAG_UPPER_RANGE_REGISTERS (offset 24)."""
        return self.int_offset == 24


def parse_program(text: str) -> Program:
    """Read what the emulator needs from an uploaded script.

    The program ends at the first unindented ``end`` after its ``def`` line;
    anything after it is ignored (as the controller does).
    """
    m = _PROGRAM.search(text)
    if not m:
        return Program(None, text=text)
    body = text[m.start():]
    end = re.search(r"^end\b", body, re.MULTILINE)
    if end:
        body = body[:end.end()]
    mi, mf = _OFFSET_INT.search(body), _OFFSET_FLOAT.search(body)
    return Program(m.group(1), int(mi.group(1)) if mi else 0, int(mf.group(1)) if mf else 0, body)


def program_complete(text: str) -> bool:
    """True once ``text`` holds a whole program (``def …`` through its ``end``) or bare lines."""
    m = _PROGRAM.search(text)
    if not m:
        return text.endswith("\n")
    return re.search(r"^end\b", text[m.start():], re.MULTILINE) is not None


# Arguments: (name, kind, first register, count), kind "d" double, "i" int.
COMMANDS = {
    0: ("clear", ()),
    1: ("moveJ", (("q", "d", 0, 6), ("speed", "d", 6, 1), ("acceleration", "d", 7, 1),
                  ("async", "i", 1, 1))),
    2: ("moveJ_IK", (("pose", "d", 0, 6), ("speed", "d", 6, 1), ("acceleration", "d", 7, 1),
                     ("async", "i", 1, 1))),
    3: ("moveL", (("pose", "d", 0, 6), ("speed", "d", 6, 1), ("acceleration", "d", 7, 1),
                  ("async", "i", 1, 1))),
    4: ("moveL_FK", (("q", "d", 0, 6), ("speed", "d", 6, 1), ("acceleration", "d", 7, 1),
                     ("async", "i", 1, 1))),
    6: ("forceMode", (("task_frame", "d", 0, 6), ("selection_vector", "i", 2, 6),
                      ("wrench", "d", 6, 6), ("type", "i", 1, 1), ("limits", "d", 12, 6))),
    7: ("forceModeStop", ()),
    8: ("zeroFtSensor", ()),
    9: ("speedJ", (("qd", "d", 0, 6), ("acceleration", "d", 6, 1), ("time", "d", 7, 1))),
    10: ("speedL", (("xd", "d", 0, 6), ("acceleration", "d", 6, 1), ("time", "d", 7, 1))),
    11: ("servoJ", (("q", "d", 0, 6), ("speed", "d", 6, 1), ("acceleration", "d", 7, 1),
                    ("time", "d", 8, 1), ("lookahead_time", "d", 9, 1), ("gain", "d", 10, 1))),
    12: ("servoC", (("pose", "d", 0, 6), ("speed", "d", 6, 1), ("acceleration", "d", 7, 1),
                    ("blend", "d", 8, 1))),
    15: ("speedStop", (("deceleration", "d", 0, 1),)),
    16: ("servoStop", (("deceleration", "d", 0, 1),)),
    17: ("setPayload", (("mass", "d", 0, 1), ("cog", "d", 1, 3))),
    18: ("teachMode", ()),
    19: ("endTeachMode", ()),
    20: ("forceModeSetDamping", (("damping", "d", 0, 1),)),
    21: ("forceModeSetGainScaling", (("scaling", "d", 0, 1),)),
    33: ("stopL", (("deceleration", "d", 0, 1), ("async", "i", 1, 1))),
    34: ("stopJ", (("deceleration", "d", 0, 1), ("async", "i", 1, 1))),
    35: ("setWatchdog", (("min_frequency", "d", 0, 1),)),
    255: ("stopScript", ()),
}

REALTIME = frozenset({24, 11, 9, 10, 6, 25, 26, 27, 38, 58, 66, 67, 68, 69, 70, 71})
"""Commands the script applies at once, keeping the status register at 1 (ready)."""

STOP_SCRIPT = 255


def command_name(cmd: int) -> str:
    return COMMANDS.get(cmd, (f"cmd_{cmd}", ()))[0]


def decode_args(cmd: int, ints, doubles) -> dict:
    """Arguments of command ``cmd`` from the input registers (relative indices).

    ``ints``/``doubles`` are indexable by relative register number (the script's
    ``read_input_integer_reg(i)``/``read_input_float_reg(i)``).
    """
    out = {}
    for name, kind, first, count in COMMANDS.get(cmd, (None, ()))[1]:
        regs = ints if kind == "i" else doubles
        vals = [int(regs[first + k]) if kind == "i" else float(regs[first + k]) for k in range(count)]
        out[name] = vals[0] if count == 1 else vals
    return out
