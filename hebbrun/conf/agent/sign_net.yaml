# Cart-pole sign network (MSc thesis, sec. 5-2; hebbrun/agents/sign_net.py): 4 -> 12 -> 24 -> 1, learned episodically
# Every key, its meaning and its default: the schema in the module above (SignNetConfig);
# this file only selects it.
defaults:
  - sign_net_schema
  - _self_
name: sign_net
