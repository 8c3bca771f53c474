# @package _global_
# Sensor degradation, sweep 2 of 3: additive Gaussian noise on the rangefinder activations
# (env.sensor_noise = its SD in activation units, clipped to [0, 1]; drawn from each run's
# seed stream). Laps protocol (10,000 ticks, learning on), 100 runs per cell, sensor length
# 350. Failure: fewer than 9 laps; stuck: fewer than 1. See docs/sensor-degradation.md.
defaults:
  - override /protocol: laps

experiment_name: sensor_noise
# the original RAAHN map, where the thesis's numbers were measured
env:
  track: raahn
repeats: 100
# One arm per (agent, sensor_noise), named <agent>_noise<SD>. Within an agent only
# env.sensor_noise varies (global_reward also sets env.controls: 2, steering +
# acceleration, in all its arms). Agents and modulations are named inline;
# tests/test_sensor_presets.py checks that they equal the agent= / modulation= group files.
arms:
  hebbian_noise0:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {sensor_noise: 0}
  hebbian_noise0.05:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {sensor_noise: 0.05}
  hebbian_noise0.1:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {sensor_noise: 0.1}
  hebbian_noise0.2:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {sensor_noise: 0.2}
  hebbian_noise0.3:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {sensor_noise: 0.3}

  raahn_noise0:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {sensor_noise: 0}
  raahn_noise0.05:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {sensor_noise: 0.05}
  raahn_noise0.1:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {sensor_noise: 0.1}
  raahn_noise0.2:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {sensor_noise: 0.2}
  raahn_noise0.3:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {sensor_noise: 0.3}

  global_reward_noise0:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, sensor_noise: 0}
  global_reward_noise0.05:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, sensor_noise: 0.05}
  global_reward_noise0.1:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, sensor_noise: 0.1}
  global_reward_noise0.2:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, sensor_noise: 0.2}
  global_reward_noise0.3:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, sensor_noise: 0.3}
