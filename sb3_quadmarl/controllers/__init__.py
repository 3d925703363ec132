"""Classical controllers evaluated exactly like trained models."""

from sb3_quadmarl.controllers.geometric import GeometricController, GeometricGains

__all__ = ["GeometricController", "GeometricGains"]
