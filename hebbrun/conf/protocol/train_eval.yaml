# Train, reset the car, evaluate with learning off (MSc 2-2-4, the author's own experiment)
# Every key, its meaning and its default: the schema in the module above (TrainEvalConfig);
# this file only selects it.
defaults:
  - train_eval_schema
  - _self_
name: train_eval
