# @package _global_
# Sensor degradation, sweep 1 of 3: rangefinder length. MSc 2-2-4 on its reference [1] (Bowren et
# al.): "if the length of the rangefinders increases, which makes distinguishing different
# situations more difficult, novelty-Raahn experiences fewer failures in completing laps
# than Hebbian". Laps protocol (10,000 ticks, learning on), 100 runs per cell, for hebbian,
# raahn and global_reward (controls 2, the thesis's own method); the thesis's length is 350.
# Failure: fewer than 9 laps (93 % of a hand-written steering rule's 9.7); stuck: fewer
# than 1 lap. The other sweeps: experiment=sensor_noise, experiment=sensor_dead.
# See docs/sensor-degradation.md.
defaults:
  - override /protocol: laps

experiment_name: sensor_degradation
# the original RAAHN map, where the thesis's numbers were measured
env:
  track: raahn
repeats: 100
# One arm per (agent, sensor_length), named <agent>_len<length>. Within an agent only
# env.sensor_length varies (global_reward also sets env.controls: 2, steering +
# acceleration, in all its arms). Agents and modulations are named inline;
# tests/test_sensor_presets.py checks that they equal the agent= / modulation= group files.
arms:
  hebbian_len350:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 350}
  hebbian_len400:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 400}
  hebbian_len450:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 450}
  hebbian_len500:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 500}
  hebbian_len550:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 550}
  hebbian_len600:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 600}
  hebbian_len700:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 700}
  hebbian_len1000:
    agent: {name: hebbian}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 1000}

  raahn_len350:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 350}
  raahn_len400:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 400}
  raahn_len450:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 450}
  raahn_len500:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 500}
  raahn_len550:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 550}
  raahn_len600:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 600}
  raahn_len700:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 700}
  raahn_len1000:
    agent: {name: raahn}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 1000}

  global_reward_len350:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, sensor_length: 350}
  global_reward_len400:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, sensor_length: 400}
  global_reward_len450:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, sensor_length: 450}
  global_reward_len500:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, sensor_length: 500}
  global_reward_len550:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, sensor_length: 550}
  global_reward_len600:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, sensor_length: 600}
  global_reward_len700:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, sensor_length: 700}
  global_reward_len1000:
    agent: {name: global_reward}
    modulation: {name: global_reward}
    env: {controls: 2, sensor_length: 1000}
