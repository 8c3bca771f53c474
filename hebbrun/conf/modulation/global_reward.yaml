# Global-reward modulation (MSc thesis, chapter 3, eqs. 3-1..3-6; hebbrun/modulation/global_reward.py): m_k = tanh(gain*(r_{k+N}-r_k)/N)
# Every key, its meaning and its default: the schema in the module above (GlobalRewardConfig);
# this file only selects it.
defaults:
  - global_reward_schema
  - _self_
name: global_reward
