# The same action at every step (hebbrun/agents/baselines.py; agent.action, default 1: push
# towards +x): the constant push the car structure's thesis wiring gives with weights
# proportional to a linear controller's. No learning: protocols evaluate it only.
# Every key, its meaning and its default: the schema (ConstantActionConfig); this file only selects it.
defaults:
  - constant_schema
  - _self_
name: constant
