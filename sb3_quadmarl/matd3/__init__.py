from sb3_quadmarl.common.buffers import MultiAgentReplayBuffer, MultiAgentReplayBufferSamples
from sb3_quadmarl.matd3.matd3 import MATD3
from sb3_quadmarl.matd3.policies import MATD3Policy, MlpPolicy, MultiAgentActor, MultiAgentCritic

__all__ = ["MATD3", "MATD3Policy", "MlpPolicy", "MultiAgentActor", "MultiAgentCritic", "MultiAgentReplayBuffer", "MultiAgentReplayBufferSamples"]
