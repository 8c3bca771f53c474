# PPO batched over seeds (hebbrun/agents/ppo/, the algorithm in hebbrun/rl/ppo.py): every seed of
# a batch trains at once on its own 8 copies of the env (cart-pole, the double pendulum), with
# stable-baselines3's algorithm and hyperparameter names (agent=ppo_sb3 is SB3 itself, the
# reference). Settings tuned by measurement on the double pendulum: 8 envs x 256 steps per
# rollout, 10 epochs of 256 minibatches, 64-64 tanh actor and critic, lr 1e-3 (3e-4 had not
# balanced (0.10, 0.10) after 150k steps; 1e-3 balances it by ~270k steps).
# Every key, its meaning and its default: the schema (BatchedPPOConfig,
# hebbrun/agents/ppo/config.py); this file only selects it.
defaults:
  - ppo_schema
  - _self_
name: ppo
