# Cart-pole sign network, small steps (docs/cartpole.md): the thesis network with eta = 0.1 instead of 1.0
# Every key, its meaning and its default: the schema in the module above (SignNetConfig);
# this file only selects it and overrides what differs.
defaults:
  - sign_net_schema
  - _self_
name: sign_net
# eta: each recorded sample changes a weight by +-eta*m (sign rule)
learning_rate: 0.1
