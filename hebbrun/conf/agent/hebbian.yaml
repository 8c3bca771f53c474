# Pure Hebbian car agent (DESIGN 3; hebbrun/agents/hebbian.py): 11 rangefinders -> 1 steering output
# Every key, its meaning and its default: the schema in the module above (HebbianConfig);
# this file only selects it.
defaults:
  - hebbian_schema
  - _self_
name: hebbian
