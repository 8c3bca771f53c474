# Bang-bang LQR on gymnasium's CartPole (hebbrun/agents/lqr.py, model: cartpole_linear_model in
# hebbrun/envs/cartpole.py): a ceiling for the learners of cartpole_solve. State cost on
# (x, x', theta, theta') weighting the pole angle as the pendulum's q does; every q and r
# tried (q in {1, 10, 100} on theta, r in {0.1, 1, 10}) balanced 100 of 100 episodes.
# Every key, its meaning and its default: the schema (LQRConfig); this file overrides q.
defaults:
  - lqr_schema
  - _self_
name: lqr
q: [1.0, 1.0, 100.0, 1.0]
