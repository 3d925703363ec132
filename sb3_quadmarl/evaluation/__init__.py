"""One evaluation protocol for every method, and the smoothness metric."""

from sb3_quadmarl.evaluation.metrics import caps_smoothness
from sb3_quadmarl.evaluation.protocol import ProtocolConfig, ProtocolRow, format_table, protocol_starts, run_protocol

__all__ = ["ProtocolConfig", "ProtocolRow", "caps_smoothness", "format_table", "protocol_starts", "run_protocol"]
