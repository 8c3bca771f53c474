# @package _global_
# Generalisation (docs/versus.md): every agent versus_car trained (on the original map) driven
# with learning off for 10,000 ticks on each track: the original map itself (the reference),
# cross, oval and clover. Each agent keeps its own controls and sensors (protocol.env_keys:
# track). The run compares one arm per trained arm and track (raahn@oval: the agents raahn
# trained, driven on oval), each saved agent driven once (n = the saved repeats of versus_car;
# repeats: the most saved agents per trained arm: the default 10 drives the first 10 of
# versus_car's 20, repeats=20 all of them).
# protocol.agents: the newest complete versus_car run (or name a run folder:
# protocol.agents=results/versus_car/<run id>).
defaults:
  - override /protocol: evaluate
  - override /agent: hebbian          # unused: each saved agent is rebuilt from its run
  - override /modulation: none

experiment_name: versus_generalise
protocol:
  agents: ${runner.results_dir}/versus_car
  ticks: 10000
  # every agent drives its frozen policy, noise off (PPO's and SAC's mean action, the Hebbian
  # output without its noise): the same evaluation for every learner
  frozen: true
arms:
  raahn: {env: {track: raahn}}
  cross: {env: {track: cross}}
  oval: {env: {track: oval}}
  clover: {env: {track: clover}}
