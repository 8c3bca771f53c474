# novelty-RAAHN (MSc thesis, sec. 2-2; hebbrun/agents/raahn.py): 11 -> 5 tied-weight autoencoder -> 1 Hebbian output
# Every key, its meaning and its default: the schema (RaahnConfig in hebbrun/agents/hebbian_network.py);
# this file only selects it.
defaults:
  - raahn_schema
  - _self_
name: raahn
