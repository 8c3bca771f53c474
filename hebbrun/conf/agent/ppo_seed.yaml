# PPO with the BSc thesis settings (Table 3 and Appendix A.3-A.4): gamma 0.99, lr 3e-4,
# GAE lambda 0.95, clip 0.2, batch size 5, 4 epochs, separate 256-256 ReLU actor and critic
# (PyTorch default init, softmax policy), critic loss weight 0.5, no entropy bonus, no
# advantage normalisation, no gradient clipping, one env. The thesis learns every
# `num_steps % num_steps == 0` step (always: on a one-sample memory, whose advantage is
# zero); its text says batch size = samples before an update, and its code follows the
# common tutorial that learns every 20 steps: n_steps 20 here. Adam eps 1e-8 (PyTorch).
# Every key, its meaning and its default: the schema in the module above (PPOConfig);
# this file only selects it and overrides what differs.
defaults:
  - ppo_sb3_schema
  - _self_
name: ppo_sb3
learning_rate: 3.0e-4
n_envs: 1
n_steps: 20
batch_size: 5
n_epochs: 4
max_grad_norm: 1.0e+9   # no clipping in the thesis code
normalize_advantage: false
net_arch_pi: [256, 256]
net_arch_vf: [256, 256]
activation: relu
ortho_init: false
adam_eps: 1.0e-8
