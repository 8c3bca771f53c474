# gymnasium's CartPole used as is (hebbrun/envs/cartpole.py); v0 = 200-step episodes as in the thesis
# Every key, its meaning and its default: the schema in the module above (CartPoleConfig);
# this file only selects it.
defaults:
  - cartpole_schema
  - _self_
name: cartpole
