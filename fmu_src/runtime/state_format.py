"""What fmi2GetFMUstate hands out, and its bytes.

Two layers:

* ``FmuState``: the slave's state (variable values, phase, input derivatives, the library's own state);
  its bytes are JSON with the library state in base64 (``STATE_FORMAT``, ``STATE_VERSION``, the FMU's
  model name: a state of another FMU or format version is refused).
* ``StateHandle``: the object behind an ``fmi2FMUstate`` pointer, the binding's phase plus the slave's
  state; serialized as ``SERIAL_MAGIC``, the phase, a newline, then the slave state's bytes.
"""
from __future__ import annotations

import base64
import json
from typing import Tuple

from .status import PHASE_BITS, FmiError

STATE_FORMAT = "ancf-fmu-state"
STATE_VERSION = 2
SERIAL_MAGIC = b"ANCF-FMI2-STATE\n"


class FmuState:
    """What fmi2GetFMUstate hands out: variable values plus the library state."""

    __slots__ = ("values", "initialised", "t0", "phase", "derivatives", "setup_tolerance", "sim", "sim_state",
                 "sim_bytes", "_bytes")

    def __init__(self, values, initialised, t0, phase, derivatives, setup_tolerance, sim=None, sim_state=None,
                 sim_bytes=None):
        self.values = values
        self.initialised = initialised
        self.t0 = t0
        self.phase = phase
        self.derivatives = derivatives
        self.setup_tolerance = setup_tolerance
        self.sim = sim              # the Simulation the opaque state belongs to
        self.sim_state = sim_state  # sim.get_state() (in memory)
        self.sim_bytes = sim_bytes  # sim.serialize_state() (after deserialisation)
        self._bytes = None

    def to_bytes(self, model_name: str) -> bytes:
        if self._bytes is None:
            sim_bytes = self.sim_bytes
            if sim_bytes is None and self.sim_state is not None:
                sim_bytes = self.sim.serialize_state(self.sim_state)
            doc = {
                "format": STATE_FORMAT,
                "version": STATE_VERSION,
                "model": model_name,
                "values": self.values,
                "initialised": self.initialised,
                "t0": self.t0,
                "phase": self.phase,
                "derivatives": self.derivatives,
                "setup_tolerance": self.setup_tolerance,
                "sim": None if sim_bytes is None else base64.b64encode(sim_bytes).decode("ascii"),
            }
            self._bytes = json.dumps(doc).encode("utf-8")
        return self._bytes

    @classmethod
    def from_bytes(cls, data: bytes, model_name: str) -> "FmuState":
        try:
            doc = json.loads(bytes(data).decode("utf-8"))
        except (UnicodeDecodeError, ValueError):
            raise FmiError(f"fmi2DeSerializeFMUstate: not a serialized state of an ancf FMU "
                           f"({len(data)} bytes that are not its JSON format)") from None
        if not isinstance(doc, dict) or doc.get("format") != STATE_FORMAT:
            raise FmiError("fmi2DeSerializeFMUstate: not a serialized state of an ancf FMU")
        if doc.get("version") != STATE_VERSION:
            raise FmiError(f"fmi2DeSerializeFMUstate: state format version {doc.get('version')!r}; "
                           f"this FMU reads version {STATE_VERSION}")
        if doc.get("model") != model_name:
            raise FmiError(f"fmi2DeSerializeFMUstate: the state belongs to FMU {doc.get('model')!r}, "
                           f"not {model_name!r}")
        sim = doc["sim"]
        return cls(doc["values"], bool(doc["initialised"]), float(doc["t0"]), doc["phase"], doc["derivatives"],
                   doc["setup_tolerance"], sim_bytes=None if sim is None else base64.b64decode(sim))


class StateHandle:
    """The object behind an fmi2FMUstate pointer: the binding's phase and the slave's own state."""

    __slots__ = ("phase", "inner")

    def __init__(self, phase, inner):
        self.phase, self.inner = phase, inner


def frame(phase: str, inner: bytes) -> bytes:
    """The serialized bytes of a handle in ``phase`` whose slave state serializes to ``inner``."""
    return SERIAL_MAGIC + phase.encode("ascii") + b"\n" + bytes(inner)


def unframe(data: bytes) -> Tuple[str, bytes]:
    """(phase, the slave state's bytes) of serialized ``data``; FmiError if it is not such a state."""
    if not data.startswith(SERIAL_MAGIC):
        raise FmiError(f"fmi2DeSerializeFMUstate: the {len(data)} bytes are not a serialized state of "
                       f"this kind of FMU")
    phase, _, inner = data[len(SERIAL_MAGIC):].partition(b"\n")
    phase = phase.decode("ascii", "replace")
    if phase not in PHASE_BITS:
        raise FmiError(f"fmi2DeSerializeFMUstate: unknown phase {phase!r} in the serialized state")
    return phase, inner
