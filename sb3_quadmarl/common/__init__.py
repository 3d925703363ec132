"""Pieces shared by the algorithms: the hook-based TD3 step, regularizers, schedules."""

from sb3_quadmarl.common.hooked_td3 import HookedTD3
from sb3_quadmarl.common.regularizers import magnitude, spatial_smoothness, temporal_smoothness
from sb3_quadmarl.common.schedules import SGDRSchedule, linear_decay

__all__ = ["HookedTD3", "SGDRSchedule", "linear_decay", "magnitude", "spatial_smoothness", "temporal_smoothness"]
