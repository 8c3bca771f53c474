# PPO on the car set up as an RL practitioner would (hebbrun/agents/ppo/): agent=ppo_car's
# settings plus the rewards divided by the running SD of the discounted return, per seed
# (normalize_reward: SB3's VecNormalize(norm_obs=False, norm_reward=True), clipped at 10) and
# the actor's and the critic's gradient norms clipped separately at max_grad_norm (clip_grad:
# separate; SB3 clips them together, so that a critic gradient ~700 times the actor's scales
# the actor's step down with it). The search over these and the other settings on `cross` is
# the preset tune_ppo_car (docs/versus.md); its best trial belongs here once the study ran.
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
normalize_reward: true
clip_grad: separate
