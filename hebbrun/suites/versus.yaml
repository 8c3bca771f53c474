# Report suite: Hebbian learning vs PPO on the same tasks (docs/versus.md).
# No thesis compares them, so there are no published values: the report shows the learning
# curves of every agent on one axis, the ticks to the first crash-free 10,000-tick episode,
# final laps, wall time, the pendulum accuracy and the generalisation matrix (the
# `sections` below and the evaluate protocol's report). versus_generalise drives the agents of the newest complete
# versus_car run of the same scale, so it comes after versus_car.
suite: versus
title: "Hebbian learning vs PPO"
source: "hebbrun's own comparison (no thesis value)"
experiments:
  - name: versus_car
    protocol: crash_count
    description: "crash_count on the original map: hebbian, raahn, global_reward, ppo x 5"
    scales:
      full: []
      smoke: ["repeats=2", "protocol.min_ticks=200", "protocol.success_ticks=1000", "protocol.max_episodes=3", "arms.ppo.agent.n_steps=128"]
  - name: versus_car_laps
    protocol: laps
    description: "the laps arm: the same agents for crash_count's tick budget (500,000 ticks), laps per 10,000 ticks"
    scales:
      full: []
      smoke: ["repeats=2", "protocol.ticks=3000", "protocol.segment_ticks=1000", "arms.ppo.agent.n_steps=128"]
  - name: versus_generalise
    protocol: evaluate
    description: "every agent of versus_car driven 10,000 ticks with learning off on raahn, cross, oval, clover"
    scales:
      full: []
      smoke: ["protocol.agents=${runner.results_dir}/versus_car_smoke", "protocol.ticks=1000"]
  - name: versus_pendulum
    protocol: angle_sweep
    description: "angle_sweep on three start pairs: ppo, lqr, the car structure (raahn + global reward, hebbian + episodic) x 3"
    scales:
      full: []
      smoke: ["repeats=1", "protocol.checkpoints=[2,4]", "protocol.max_episodes=4", "protocol.max_steps=2000", "protocol.eval_episodes=2", "protocol.accuracy_window=2"]
# Sections that show several experiments together: the first sample of each listed experiment
# in the report, built by the `combined` report part of `protocol` (hebbrun/protocols/reports).
sections:
  - heading: "Hebbian learning vs PPO: the car"
    experiments: [versus_car, versus_car_laps]
    protocol: crash_count
  - heading: "Hebbian learning vs PPO: the double pendulum"
    experiments: [versus_pendulum]
    protocol: angle_sweep
