"""Export each trained actor (observation -> physical action) as TorchScript or ONNX, with a manifest
and the observation builder (``python -m sb3_quadmarl.export``; README.md, "Deploy"), and fly an export as a policy."""

from sb3_quadmarl.deploy.actors import ActionMap, ExportError, PhysicalActor, action_maps, physical_actors
from sb3_quadmarl.deploy.exporter import export
from sb3_quadmarl.deploy.policy import ExportedPolicy
from sb3_quadmarl.deploy.sources import ExportSource, load_source
from sb3_quadmarl.deploy.writers import FORMATS, load_export, onnx_available

__all__ = ["FORMATS", "ActionMap", "ExportError", "ExportSource", "ExportedPolicy", "PhysicalActor", "action_maps", "export", "load_export",
           "load_source", "onnx_available", "physical_actors"]
