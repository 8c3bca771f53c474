# @package _global_
# Hebbian learning vs PPO on the double pendulum (docs/versus.md):
# angle_sweep on three start pairs for PPO (the tuned agent of ppo_angle_sweep), the bang-bang
# LQR (a ceiling: no learning) and the Hebbian car structure on the 6-dim state with the
# eq. 5-3-style preprocessing and 2 actions: novelty-RAAHN with the real-time global reward of
# eqs. 5-5/5-6 (the thesis's cart-pole car structure; both angles weighted as cart-pole's) and
# the pure Hebbian agent with the episodic modulation m = R - 1, R = steps / 500 (the reading
# that solved cart-pole with the sign network). Budgets as ppo_angle_sweep: 10^4 episodes or
# 500,000 steps; training stops once the last 100 episodes all balanced. The arms name their
# agents inline (the group files agent=ppo, lqr, raahn, hebbian only select their schemas).
# Separating wiring from learning (docs/model.md, "Bias input and centred inputs"): the
# thesis wiring feeds the Hebbian layer v / (2h) + 1/2 with no bias, so a linear controller's
# weights become a constant push; the *_bias arms are the same two Hebbian arms with a bias
# input (agent.bias_input: true, a learned weight on a constant 1). Two non-learning floors
# from the same evaluation starts: uniform random actions (agent=random) and the constant
# push +F (agent=constant).
defaults:
  - override /env: double_pendulum
  - override /agent: ppo
  - override /modulation: none
  - override /protocol: angle_sweep

experiment_name: versus_pendulum
repeats: 20
protocol:
  max_steps: 500000
  max_episodes: 10000
  stop_at_train_accuracy: 100
arms:
  ppo_theta0.05_phi0.05:
    env: {theta0: 0.05, phi0: 0.05}
    agent: {name: ppo}
    modulation: {name: none}
  ppo_theta0.10_phi0.10:
    env: {theta0: 0.10, phi0: 0.10}
    agent: {name: ppo}
    modulation: {name: none}
  ppo_theta0.15_phi0.15:
    env: {theta0: 0.15, phi0: 0.15}
    agent: {name: ppo}
    modulation: {name: none}
  lqr_theta0.05_phi0.05:
    env: {theta0: 0.05, phi0: 0.05}
    agent: {name: lqr}
    modulation: {name: none}
  lqr_theta0.10_phi0.10:
    env: {theta0: 0.10, phi0: 0.10}
    agent: {name: lqr}
    modulation: {name: none}
  lqr_theta0.15_phi0.15:
    env: {theta0: 0.15, phi0: 0.15}
    agent: {name: lqr}
    modulation: {name: none}
  car_structure_theta0.05_phi0.05:
    env: {theta0: 0.05, phi0: 0.05}
    agent: {name: raahn}
    modulation: {name: global_reward, state_weights: [0.1, 0.1, 1.3, 0.1, 1.3, 0.1]}
  car_structure_theta0.10_phi0.10:
    env: {theta0: 0.10, phi0: 0.10}
    agent: {name: raahn}
    modulation: {name: global_reward, state_weights: [0.1, 0.1, 1.3, 0.1, 1.3, 0.1]}
  car_structure_theta0.15_phi0.15:
    env: {theta0: 0.15, phi0: 0.15}
    agent: {name: raahn}
    modulation: {name: global_reward, state_weights: [0.1, 0.1, 1.3, 0.1, 1.3, 0.1]}
  hebbian_episodic_theta0.05_phi0.05:
    env: {theta0: 0.05, phi0: 0.05}
    agent: {name: hebbian}
    modulation: {name: episodic, baseline: optimum, perfect_steps: 500}
  hebbian_episodic_theta0.10_phi0.10:
    env: {theta0: 0.10, phi0: 0.10}
    agent: {name: hebbian}
    modulation: {name: episodic, baseline: optimum, perfect_steps: 500}
  hebbian_episodic_theta0.15_phi0.15:
    env: {theta0: 0.15, phi0: 0.15}
    agent: {name: hebbian}
    modulation: {name: episodic, baseline: optimum, perfect_steps: 500}
  car_structure_bias_theta0.05_phi0.05:
    env: {theta0: 0.05, phi0: 0.05}
    agent: {name: raahn, bias_input: true}
    modulation: {name: global_reward, state_weights: [0.1, 0.1, 1.3, 0.1, 1.3, 0.1]}
  car_structure_bias_theta0.10_phi0.10:
    env: {theta0: 0.10, phi0: 0.10}
    agent: {name: raahn, bias_input: true}
    modulation: {name: global_reward, state_weights: [0.1, 0.1, 1.3, 0.1, 1.3, 0.1]}
  car_structure_bias_theta0.15_phi0.15:
    env: {theta0: 0.15, phi0: 0.15}
    agent: {name: raahn, bias_input: true}
    modulation: {name: global_reward, state_weights: [0.1, 0.1, 1.3, 0.1, 1.3, 0.1]}
  hebbian_episodic_bias_theta0.05_phi0.05:
    env: {theta0: 0.05, phi0: 0.05}
    agent: {name: hebbian, bias_input: true}
    modulation: {name: episodic, baseline: optimum, perfect_steps: 500}
  hebbian_episodic_bias_theta0.10_phi0.10:
    env: {theta0: 0.10, phi0: 0.10}
    agent: {name: hebbian, bias_input: true}
    modulation: {name: episodic, baseline: optimum, perfect_steps: 500}
  hebbian_episodic_bias_theta0.15_phi0.15:
    env: {theta0: 0.15, phi0: 0.15}
    agent: {name: hebbian, bias_input: true}
    modulation: {name: episodic, baseline: optimum, perfect_steps: 500}
  random_theta0.05_phi0.05:
    env: {theta0: 0.05, phi0: 0.05}
    agent: {name: random}
    modulation: {name: none}
  random_theta0.10_phi0.10:
    env: {theta0: 0.10, phi0: 0.10}
    agent: {name: random}
    modulation: {name: none}
  random_theta0.15_phi0.15:
    env: {theta0: 0.15, phi0: 0.15}
    agent: {name: random}
    modulation: {name: none}
  constant_theta0.05_phi0.05:
    env: {theta0: 0.05, phi0: 0.05}
    agent: {name: constant}
    modulation: {name: none}
  constant_theta0.10_phi0.10:
    env: {theta0: 0.10, phi0: 0.10}
    agent: {name: constant}
    modulation: {name: none}
  constant_theta0.15_phi0.15:
    env: {theta0: 0.15, phi0: 0.15}
    agent: {name: constant}
    modulation: {name: none}
