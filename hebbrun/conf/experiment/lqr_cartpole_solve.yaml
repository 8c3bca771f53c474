# @package _global_
# Bang-bang LQR of gymnasium's linearised CartPole on cartpole_solve (a ceiling: no learning;
# solved as soon as the first window of 100 episodes is in). Compare with cartpole_solve.
defaults:
  - override /env: cartpole
  - override /agent: lqr_cartpole
  - override /modulation: none
  - override /protocol: cartpole_solve
experiment_name: lqr_cartpole_solve
repeats: 10
