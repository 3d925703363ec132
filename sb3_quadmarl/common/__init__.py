"""Pieces shared by the algorithms: the hook-based TD3 step, regularizers, schedules."""

from sb3_quadmarl.common.hooked_td3 import HookedTD3
from sb3_quadmarl.common.regularized_td3 import RegularizedTD3
from sb3_quadmarl.common.regularizers import CAPSGroup, caps_penalty, perturb
from sb3_quadmarl.common.schedules import SGDRSchedule, linear_decay

__all__ = ["CAPSGroup", "HookedTD3", "RegularizedTD3", "SGDRSchedule", "caps_penalty", "linear_decay", "perturb"]
