# No modulation (hebbrun/modulation/none.py): m = 0 on every tick (ablation arm). The Hebbian
# layer learns nothing, but eq. 2-12's weight noise is still added on every learning tick, so
# its weights random-walk (agent.noise_when_unmodulated=false: they never change); the
# autoencoder and the novelty buffer still learn
# Every key, its meaning and its default: the schema in the module above (NoModulationConfig);
# this file only selects it.
defaults:
  - none_schema
  - _self_
name: none
