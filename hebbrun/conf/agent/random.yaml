# Uniform random actions (hebbrun/agents/baselines.py): the floor a learner must rise above on
# a discrete-action env (the double pendulum, cart-pole). No learning: protocols evaluate it only.
# Every key, its meaning and its default: the schema (RandomActionConfig); this file only selects it.
defaults:
  - random_schema
  - _self_
name: random
