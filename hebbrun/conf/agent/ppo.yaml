# PPO (stable-baselines3, CPU, 1 torch thread), tuned by measurement on the double pendulum
# (hebbrun/agents/ppo.py): 8 batched numpy envs x 256 steps per rollout, 10 epochs of 256
# minibatches, 64-64 tanh actor and critic, lr 1e-3 (3e-4 had not balanced (0.10, 0.10)
# after 150k steps; 1e-3 balances it by ~270k steps, ~60 s on one core).
name: ppo
learning_rate: 1.0e-3
n_envs: 8
n_steps: 256           # per env
batch_size: 256
n_epochs: 10
gamma: 0.99
gae_lambda: 0.95
clip_range: 0.2
ent_coef: 0.0
vf_coef: 0.5
max_grad_norm: 0.5
normalize_advantage: true
net_arch_pi: [64, 64]
net_arch_vf: [64, 64]
activation: tanh
ortho_init: true
adam_eps: 1.0e-5
batched_env: true      # batched numpy double pendulum (else DummyVecEnv of gymnasium envs)
threads: 1
lr_schedule: constant  # constant | linear (to learning_rate * lr_final_fraction over the step budget)
lr_final_fraction: 0.0
