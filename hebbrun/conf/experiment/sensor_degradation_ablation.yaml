# @package _global_
# Does the stated mechanism carry sensor_degradation's result? MSc 2-2-4 (after Bowren et
# al.) credits novelty-RAAHN's robustness to longer rangefinders to its autoencoder features
# learned from the novelty buffer. Each arm removes one part of that mechanism, at the
# rangefinder lengths where hebbian and raahn part (450, 500, 550; docs/sensor-degradation.md),
# laps protocol (10,000 ticks, learning on), 100 runs per cell as sensor_degradation:
#   raahn                 the thesis's novelty-RAAHN (the reference);
#   raahn_frozen_encoder  the autoencoder never learns (agent.encoder_learning: false): the
#                         Hebbian layer learns on random fixed features;
#   raahn_fifo_buffer     the autoencoder learns from the 500 most recent experiences
#                         (agent.buffer: fifo) instead of the 500 most novel;
#   raahn_buffer100 / raahn_buffer2000   the novelty buffer with 100 / 2,000 experiences
#                         (agent.buffer_capacity; the thesis: 500);
#   hebbian               no feature layer at all (sensor_degradation's hebbian arm).
# Failure / stuck as sensor_degradation (fewer than 9 / 1 laps); compare whole laps
# distributions per cell, not only the threshold shares.
defaults:
  - override /protocol: laps

experiment_name: sensor_degradation_ablation
env:
  track: raahn
repeats: 100
arms:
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
  raahn_frozen_encoder_len450:
    agent: {name: raahn, encoder_learning: false}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 450}
  raahn_frozen_encoder_len500:
    agent: {name: raahn, encoder_learning: false}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 500}
  raahn_frozen_encoder_len550:
    agent: {name: raahn, encoder_learning: false}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 550}
  raahn_fifo_buffer_len450:
    agent: {name: raahn, buffer: fifo}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 450}
  raahn_fifo_buffer_len500:
    agent: {name: raahn, buffer: fifo}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 500}
  raahn_fifo_buffer_len550:
    agent: {name: raahn, buffer: fifo}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 550}
  raahn_buffer100_len450:
    agent: {name: raahn, buffer_capacity: 100}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 450}
  raahn_buffer100_len500:
    agent: {name: raahn, buffer_capacity: 100}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 500}
  raahn_buffer100_len550:
    agent: {name: raahn, buffer_capacity: 100}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 550}
  raahn_buffer2000_len450:
    agent: {name: raahn, buffer_capacity: 2000}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 450}
  raahn_buffer2000_len500:
    agent: {name: raahn, buffer_capacity: 2000}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 500}
  raahn_buffer2000_len550:
    agent: {name: raahn, buffer_capacity: 2000}
    modulation: {name: wall_avoidance}
    env: {sensor_length: 550}
