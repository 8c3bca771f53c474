# Linear-policy PPO on the car (hebbrun/agents/ppo/, the algorithm in hebbrun/rl/ppo.py): the
# actor's mean is linear in the observations (net_arch_pi: [], SB3's action_net alone: one
# weight per sensor and a bias, the form of a Braitenberg rule such as the Hebbian agents'
# output layer), the critic stays a 64-64 tanh MLP. Otherwise agent=ppo_car's settings with
# the practitioner's set-up: rewards divided by the running SD of the discounted return
# (normalize_reward, SB3's VecNormalize) and the actor's and the critic's gradients clipped
# separately (clip_grad: separate).
# Every key, its meaning and its default: the schema (BatchedPPOConfig,
# hebbrun/agents/ppo/config.py); this file only selects it and overrides what differs.
defaults:
  - ppo_schema
  - _self_
name: ppo
learning_rate: 3.0e-4
n_envs: 1
n_steps: 512
batch_size: 64
log_std_init: -1.0
net_arch_pi: []
normalize_reward: true
clip_grad: separate
