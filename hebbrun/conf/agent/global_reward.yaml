# Global-reward car agent (MSc thesis, Algorithm 2, sec. 5-1; hebbrun/agents/global_reward.py): raahn with 2 outputs,
# steering + acceleration (needs env.controls=2); pair with modulation=global_reward
# Every key, its meaning and its default: the schema in the module above (GlobalRewardAgentConfig);
# this file only selects it.
defaults:
  - global_reward_schema
  - _self_
name: global_reward
