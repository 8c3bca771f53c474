# Episodic modulation of the cart-pole agents (MSc thesis, sec. 5-2, eqs. 5-7..5-9; hebbrun/modulation/episodic.py): m = 1 - steps/200
# Every key, its meaning and its default: the schema in the module above (EpisodicConfig);
# this file only selects it.
defaults:
  - episodic_schema
  - _self_
name: episodic
