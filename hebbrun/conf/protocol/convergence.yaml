# Episodes of fixed length, car reset each episode, agent kept; mean reward per episode (MSc Fig. 5-1)
# Every key, its meaning and its default: the schema in the module above (ConvergenceConfig);
# this file only selects it.
defaults:
  - convergence_schema
  - _self_
name: convergence
