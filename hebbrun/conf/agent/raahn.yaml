# novelty-RAAHN (DESIGN 3; hebbrun/agents/raahn.py): 11 -> 5 tied-weight autoencoder -> 1 Hebbian output
# Every key, its meaning and its default: the schema in the module above (RaahnConfig);
# this file only selects it.
defaults:
  - raahn_schema
  - _self_
name: raahn
