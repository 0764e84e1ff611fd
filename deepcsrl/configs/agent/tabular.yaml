# @package agent
# Tabular minimax-Q (the paper's Algorithm 1), vectorized over num_envs plays.
# Every option, its default and why: the fields of deepcsrl.learn.config.TabularConfig,
# registered as the structured config agent/tabular_schema (deepcsrl/configs/schema.py);
# `deepcsrl-train --cfg job` prints them all. Set any with agent.OPTION=VALUE; one the agent does
# not have is refused.
defaults:
  - tabular_schema
  - _self_
