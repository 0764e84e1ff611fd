# @package agent
# Deep minimax-Q (DQN-style): a Q-network over product states, replay on the device, target
# network, double Q-learning (argmax at controller states, argmin at environment states).
# Every option, its default and why: the fields of deepcsrl.learn.config.DeepConfig, registered as
# the structured config agent/deep_schema (deepcsrl/configs/schema.py); `deepcsrl-train --cfg job`
# prints them all. Set any with agent.OPTION=VALUE; one the agent does not have is refused.
defaults:
  - deep_schema
  - _self_
