# @package _global_
# BSc Tables 5-6 with the tuned PPO: the seven start pairs, checkpoints at 100 ... 10,000
# episodes, then on to the step budget. Training stops once the last 100 training episodes
# all balanced (then the final checkpoint evaluates 100 deterministic episodes).
# Published (thesis accuracy, its own definition): 55.9-91.9 %, 17-29 min per pair.
# Budgets (docs/ppo.md): the five easy pairs stop early at 100 % train accuracy (a few
# 100k steps); (0.15, 0.00) balances for only ~75-80 % of its noisy starts even in
# principle (LQR 74 %, a bang-bang schedule search ~78 %), so it never stops early and gets
# 1.5M steps, 16 envs, 128-128 networks and a linearly decaying lr (over seeds 0-2 at the
# LQR's level; 800k steps with the plain preset gave 51-71 %); (0.00, 0.15) cannot be balanced at all with +-10 N
# inside 12 degrees (LQR, even with unbounded force, 0 %), so it gets 100k steps only.
defaults:
  - override /env: double_pendulum
  - override /agent: ppo
  - override /modulation: none
  - override /protocol: angle_sweep
experiment_name: ppo_angle_sweep
repeats: 1
protocol:
  max_steps: 500000
  max_episodes: 1000000        # the step budget ends training (checkpoints stay at <= 10^4)
  stop_at_train_accuracy: 100
  arm_max_steps:
    theta0.00_phi0.15: 100000
    theta0.15_phi0.00: 1500000
arms:
  theta0.05_phi0.05: {env: {theta0: 0.05, phi0: 0.05}}
  theta0.10_phi0.10: {env: {theta0: 0.10, phi0: 0.10}}
  theta0.15_phi0.15: {env: {theta0: 0.15, phi0: 0.15}}
  theta0.05_phi0.10: {env: {theta0: 0.05, phi0: 0.10}}
  theta0.10_phi0.05: {env: {theta0: 0.10, phi0: 0.05}}
  theta0.00_phi0.15: {env: {theta0: 0.00, phi0: 0.15}}
  theta0.15_phi0.00: {env: {theta0: 0.15, phi0: 0.00}, agent: {lr_schedule: linear, n_envs: 16,
                                                            net_arch_pi: [128, 128],
                                                            net_arch_vf: [128, 128]}}
