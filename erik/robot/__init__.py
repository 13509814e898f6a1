"""The serial robot bridge: calibration, wire protocols, and a fixed-rate output thread.

This subpackage is the only part of erik that imports pyserial (lazily, when a port is
opened, in erik.robot.port), so calibration files and encoders work without it. See
docs/robot.md.

Modules: ``calibration`` (joint and servo limits; its TOML reader ``calibration_file``, its
rules ``calibration_checks``, the rig zero it refers to ``calibration_zero``), ``protocols`` (wire
encoders and parsers), ``pipeline`` (filter → clamp → encode), ``timing`` (output ticks,
reconnect back-off), ``port`` (the serial link), ``stats`` (counters), ``bridge`` (the
output thread), ``player`` (animations, ``play``, offline ``simulate`` / ``dry_run``),
``session`` (a whole live run), ``fake`` (a pty servo controller for tests).
Also ``acks`` (what devices answer), ``feedback`` (per protocol: probes, pose read, speed
limits), ``flow`` (what the device took, stalls), ``output`` (the loop, one ``poll`` at a
time), ``startup`` (the start pose), ``device_model`` and ``fake_port`` (a simulated
device and port on a fake clock: ``SimulatedPort``, ``FakeClock``, ``make_device_model``).
"""

from .bridge import Bridge as Bridge
from .calibration import Calibration as Calibration
from .calibration import JointCalibration as JointCalibration
from .calibration_file import load_calibration as load_calibration
from .calibration_file import parse_calibration as parse_calibration
from .device_model import make_device_model as make_device_model
from .fake_port import FakeClock as FakeClock
from .fake_port import SimulatedPort as SimulatedPort
from .pipeline import FramePipeline as FramePipeline
from .player import DryRun as DryRun
from .player import StreamInput as StreamInput
from .player import dry_run as dry_run
from .player import load_animation as load_animation
from .player import load_stream as load_stream
from .player import play as play
from .player import simulate as simulate
from .protocols import PROTOCOL_NAMES as PROTOCOL_NAMES
from .protocols import ProtocolError as ProtocolError
from .protocols import make_protocol as make_protocol
from .session import Progress as Progress
from .session import StreamInterrupted as StreamInterrupted
from .session import StreamSummary as StreamSummary
from .session import stream_animation as stream_animation
from .stats import BridgeStats as BridgeStats

__all__ = [
    "Bridge",
    "BridgeStats",
    "Calibration",
    "DryRun",
    "FakeClock",
    "FramePipeline",
    "JointCalibration",
    "PROTOCOL_NAMES",
    "Progress",
    "ProtocolError",
    "SimulatedPort",
    "StreamInput",
    "StreamInterrupted",
    "StreamSummary",
    "dry_run",
    "load_animation",
    "load_calibration",
    "load_stream",
    "make_device_model",
    "make_protocol",
    "parse_calibration",
    "play",
    "simulate",
    "stream_animation",
]
