# Double pendulum start-angle sweep (BSc Tables 5-6; hebbrun/protocols/angle_sweep.py).
# Per arm (one start pair): train, and at each checkpoint record cumulative reward, mean
# episode length, train accuracy (last 100 episodes) and eval accuracy (100 deterministic
# episodes). Non-learning agents (lqr) are evaluated only.
name: angle_sweep
checkpoints: [100, 500, 1000, 5000, 10000]   # training episodes (thesis Table 6)
max_episodes: 10000          # thesis: 10^4 episodes per start pair
max_steps: 600000            # training env-step budget per repeat (ends training first)
eval_episodes: 100           # deterministic evaluation episodes per checkpoint
accuracy_window: 100         # train accuracy over the last N training episodes
stop_at_train_accuracy: null # e.g. 100: stop once the whole window balanced (saves time)
arm_max_steps: {}            # arm name -> its own training step budget (else max_steps)
