# SAC batched over seeds learning online on the car track (hebbrun/agents/sac/learner.py, the
# algorithm in hebbrun/rl/sac.py): stable-baselines3's SAC (twin critics, target networks,
# learned entropy coefficient, a replay buffer per seed) for all seeds in one set of tensors,
# fed from the protocol's ticks and its reward. 64-64 networks and minibatches of 64 (SB3's
# defaults 256-256 / 256 cost some 60 times the arithmetic per gradient step), the last
# 100,000 ticks in the replay buffer.
# Schedule: one gradient step every 4 ticks (train_freq 4, gradient_steps 1). A gradient step
# of 20 seeds costs 8-16 ms of CPU on one core of the 2-core dev machine (load 6-13), so SB3's
# default schedule (one step per tick: agent.train_freq=1) runs at about 1,300 seed-ticks per
# CPU-second at 20 seeds, train_freq 4 at about 4,900-8,000 and train_freq 8 at about 9,600
# (load 13; benchmarks/bench_rl.py measures both schedules against SB3 at the same settings).
# Every key, its meaning and its default: the schema (SACConfig, hebbrun/agents/sac/config.py);
# this file only selects it and overrides what differs.
defaults:
  - sac_schema
  - _self_
name: sac
train_freq: 4
