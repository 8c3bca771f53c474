# @package _global_
# MSc 5-2: CartPole-v0 until the mean return of 100 consecutive episodes reaches 195; 10 runs.
# Published: the sign network with episodic global reward solves it in 343.3 episodes on
# average. Arms (measured results in docs/cartpole.md):
#   sign_net          the thesis's literal rule: m = 1 - R (eq. 5-9), eta = 1
#   sign_net_optimum  the same network and sign rule with m = R - 1 (failures unlearned) and
#                     eta = 0.1: the smallest variant found that solves reliably
#   car_structure     novelty-RAAHN with eq. 5-3 preprocessing and the real-time global reward
#                     of eqs. 5-5/5-6: the attempt the thesis reports as failing
defaults:
  - /agent@arms.sign_net.agent: sign_net
  - /modulation@arms.sign_net.modulation: episodic
  - /agent@arms.sign_net_optimum.agent: sign_net_eta01
  - /modulation@arms.sign_net_optimum.modulation: episodic_optimum
  - /agent@arms.car_structure.agent: raahn
  - /modulation@arms.car_structure.modulation: global_reward
  - override /env: cartpole
  - override /protocol: cartpole_solve

experiment_name: cartpole_solve
repeats: 10
protocol:
  # the thesis's criterion, written out (null would take the env's declared 195 too): the
  # published comparison checks it
  threshold: 195.0
