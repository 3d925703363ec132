import sys

from sb3_quadmarl.common import buffers as _buffers
from sb3_quadmarl.common.buffers import MultiAgentReplayBuffer, MultiAgentReplayBufferSamples
from sb3_quadmarl.matd3.matd3 import MATD3
from sb3_quadmarl.matd3.policies import MATD3Policy, MlpPolicy, MultiAgentActor, MultiAgentCritic

# a saved model names its replay_buffer_class by module: those saved before the buffer moved to
# common/ name sb3_quadmarl.matd3.buffers
sys.modules.setdefault(f"{__name__}.buffers", _buffers)

__all__ = ["MATD3", "MATD3Policy", "MlpPolicy", "MultiAgentActor", "MultiAgentCritic", "MultiAgentReplayBuffer", "MultiAgentReplayBufferSamples"]
