# Pure Hebbian car agent (MSc thesis, sec. 2-2-1; hebbrun/agents/hebbian.py): 11 rangefinders -> 1 steering output
# Every key, its meaning and its default: the schema (HebbianConfig in hebbrun/agents/hebbian_network.py);
# this file only selects it.
defaults:
  - hebbian_schema
  - _self_
name: hebbian
