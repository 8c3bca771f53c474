# No modulation (hebbrun/modulation/none.py): m = 0, the Hebbian layer never changes (ablation arm)
# Every key, its meaning and its default: the schema in the module above (NoModulationConfig);
# this file only selects it.
defaults:
  - none_schema
  - _self_
name: none
