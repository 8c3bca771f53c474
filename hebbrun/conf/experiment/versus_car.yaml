# @package _global_
# Hebbian learning vs deep RL on the car (docs/versus.md): crash_count on the original map,
# 20 repeats per arm. Every agent learns online during the protocol's ticks.
#
# Like for like (the reward only; the controls and observations of the arm's env):
#   global_reward           raahn with global-reward modulation (MSc Algorithm 2, eqs. 3-1..3-6)
#                           from the particular reward eq. 5-1, steering + acceleration
#                           (controls 2), as the thesis's crash experiment (sec. 5-1-2)
#   global_reward_steering  the same structure and modulation steering only (controls 1, as
#                           PPO and SAC): agent raahn (one output), modulation global_reward
#   ppo                     PPO batched over seeds, steering only, from the protocol's reward
#                           (eq. 5-1 of the state after each move, minus 100 per crash and 7 per
#                           blocked tick: with controls=1 the speed term stays, so a blocked
#                           tick then earns about 0), with the best settings of the study
#                           tune_ppo_car on `cross` (agent=ppo_car_tuned: running return
#                           normalisation of the reward, actor and critic clipped separately,
#                           the learning rate, rollout, networks, gamma, entropy it found)
#   ppo_linear              the same PPO with a policy linear in the observations
#                           (agent=ppo_car_linear)
#   sac                     SAC batched over seeds from the same reward, with the best
#                           settings of the study tune_sac_car on `cross` (agent=sac_car_tuned)
# Privileged information (the suffix _feeler): the thesis's wall-avoidance arms learn from
# the modulation of wall avoidance (MSc eq. 2-13), which reads the feeler (the wall's distance
# and angle), information the reward-only arms never get:
#   hebbian_feeler, raahn_feeler
# The Hebbian agents ignore the protocol's reward. The laps arm at the same tick budget is the
# preset versus_car_laps; versus_generalise drives the agents saved here on other tracks.
defaults:
  - /agent@arms.hebbian_feeler.agent: hebbian
  - /modulation@arms.hebbian_feeler.modulation: wall_avoidance
  - /agent@arms.raahn_feeler.agent: raahn
  - /modulation@arms.raahn_feeler.modulation: wall_avoidance
  - /agent@arms.global_reward.agent: global_reward
  - /modulation@arms.global_reward.modulation: global_reward
  - /agent@arms.global_reward_steering.agent: raahn
  - /modulation@arms.global_reward_steering.modulation: global_reward
  - /agent@arms.ppo.agent: ppo_car_tuned
  - /modulation@arms.ppo.modulation: none
  - /agent@arms.ppo_linear.agent: ppo_car_linear
  - /modulation@arms.ppo_linear.modulation: none
  - /agent@arms.sac.agent: sac_car_tuned
  - /modulation@arms.sac.modulation: none
  - override /protocol: crash_count

experiment_name: versus_car
env:
  track: raahn
repeats: 20
protocol:
  record_repeats: 0
  crash_penalty: 100
  blocked_penalty: 7
  # frozen-policy evaluation every 2,500 learning ticks: each seed's current policy with
  # learning and exploration noise off, 10,000 ticks on a separate simulator of the same track
  eval_every: 2500
arms:
  global_reward:
    env: {controls: 2}
  global_reward_steering:
    env: {controls: 1}
