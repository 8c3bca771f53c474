# Saved agents of a finished run driven with learning off on this experiment's env/track
# (generalisation test): protocol.agents=results/<experiment>/<run id> (or results/<experiment>
# for its newest complete run).
# Every key, its meaning and its default: the schema in the module above (EvaluateConfig);
# this file only selects it.
defaults:
  - evaluate_schema
  - _self_
name: evaluate
