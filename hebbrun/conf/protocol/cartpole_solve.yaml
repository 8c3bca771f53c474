# Episodes until CartPole is solved (MSc 5-2; hebbrun/protocols/cartpole_solve.py)
# Every key, its meaning and its default: the schema in the module above (CartPoleSolveConfig);
# this file only selects it.
defaults:
  - cartpole_solve_schema
  - _self_
name: cartpole_solve
