from sb3_quadmarl.caps_td3.caps_td3 import CAPSTD3
from sb3_quadmarl.caps_td3.policies import CAPSTD3Policy, MlpPolicy

__all__ = ["CAPSTD3", "CAPSTD3Policy", "MlpPolicy"]
