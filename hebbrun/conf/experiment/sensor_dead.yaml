# @package _global_
# Sensor degradation, sweep 3 of 3: dead rangefinders (env.dead_sensors, indices reading 0): none,
# the middle one (5, straight ahead: also eq. 5-1's distance term), one side (0, left,
# -90 degrees: the outer wall on this clockwise track) and two (4 and 6, either side of
# straight ahead). Laps protocol (10,000 ticks, learning on), 100 runs per cell, sensor
# length 350. Failure: fewer than 9 laps; stuck: fewer than 1. See
# docs/sensor-degradation.md.
defaults:
  - override /protocol: laps

experiment_name: sensor_dead
# the original RAAHN map, where the thesis's numbers were measured
env:
  track: raahn
repeats: 100
# One arm per (agent, dead_sensors), named <agent>_dead<indices>. Within an agent only
# env.dead_sensors varies (global_reward also sets env.controls: 2, steering +
# acceleration, in all its arms). Agents and modulations are named inline;
# tests/test_sensor_presets.py checks that they equal the agent= / modulation= group files.
arms:
  hebbian_dead_none:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {dead_sensors: []}
  hebbian_dead5:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {dead_sensors: [5]}
  hebbian_dead0:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {dead_sensors: [0]}
  hebbian_dead4_6:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {dead_sensors: [4, 6]}

  raahn_dead_none:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {dead_sensors: []}
  raahn_dead5:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {dead_sensors: [5]}
  raahn_dead0:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {dead_sensors: [0]}
  raahn_dead4_6:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {dead_sensors: [4, 6]}

  global_reward_dead_none:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, dead_sensors: []}
  global_reward_dead5:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, dead_sensors: [5]}
  global_reward_dead0:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, dead_sensors: [0]}
  global_reward_dead4_6:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, dead_sensors: [4, 6]}
