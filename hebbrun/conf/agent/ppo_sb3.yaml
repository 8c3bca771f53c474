# PPO of stable-baselines3 (CPU, 1 torch thread; the reference of agent=ppo), tuned by measurement on the double pendulum
# (hebbrun/agents/ppo_sb3/): 8 batched numpy envs x 256 steps per rollout, 10 epochs of 256
# minibatches, 64-64 tanh actor and critic, lr 1e-3 (3e-4 had not balanced (0.10, 0.10)
# after 150k steps; 1e-3 balances it by ~270k steps, ~60 s on one core).
# Every key, its meaning and its default: the schema in the module above (PPOConfig);
# this file only selects it.
defaults:
  - ppo_sb3_schema
  - _self_
name: ppo_sb3
