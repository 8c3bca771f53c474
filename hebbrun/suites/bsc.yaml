# Report suite: the BSc thesis "PPO on an inverted double pendulum on a cart",
# (sec. 7.1 Tables 5 and 6, sec. 7.2
# Figs. 10-13, Appendix B).
#
# Reading notes on the published numbers (checked against Appendix B, which prints the
# same runs' "Execution Time: hh:mm:ss" and "Total reward for N games"):
# - The "Time taken (min)" columns are minutes.seconds, not decimal minutes: Table 6's
#   0.19 / 1.28 / 3.26 / 13.50 / 28.11 for (0.15, 0.00) are Appendix B.7's 00:00:19,
#   00:01:28, 00:03:26, 00:13:50, 00:28:11. Table 5's "23.4" for (0.10, 0.05) is 23:40
#   (Appendix B.5 "00:23:40", Table 6 "23.40"). Times are kept here exactly as printed and
#   converted by hebbrun.protocols.reports.angle_sweep.thesis_minutes().
# - One "episode" of the thesis is 10 games, reward 1 per balanced game, so Table 6's
#   accuracy is reward / (10 * episodes) in %; Table 5's "averaged accuracy" is the mean of
#   the five Table 6 checkpoint accuracies of that start pair (e.g. (72.00 + 71.90 + 72.13 +
#   62.29 + 72.30) / 5 = 70.12). Our accuracy is defined differently (docs/model.md:
#   the % of episodes balanced for the whole 500-step horizon); both are shown, labelled.
# - Inconsistencies left as printed: Table 5 gives 72,728 for (0.05, 0.05) where Table 6
#   gives 72,283 at 10,000 episodes (and 72,283 / 10^5 = 72.28 %, not the printed 72.30 %);
#   Table 6's (0.05, 0.10) at 500 episodes prints 65.54 % where its reward 3,127 gives
#   62.54 %; Appendix B.3 gives 28,097 for (0.15, 0.15) at 5,000 episodes where Table 6
#   gives 28,907. Every other accuracy is reward / (10 * episodes) to the printed digits.
suite: bsc
title: "BSc thesis: PPO on the inverted double pendulum on a cart"
source: "BSc thesis (bsc-thesis-ppo-double-pendulum.txt)"
experiments:
  - name: ppo_angle_sweep
    protocol: angle_sweep
    description: "PPO (tuned `ppo` preset) per start (theta, phi); checkpoints at 100 ... 10,000 episodes"
    scales:
      full: []
      smoke: ["repeats=1", "protocol.checkpoints=[2,4]", "protocol.max_episodes=4", "protocol.max_steps=2000", "protocol.eval_episodes=2", "protocol.accuracy_window=2"]
    # One training run per start pair, evaluated at the five checkpoints of Table 6.
    published_scale:
      runs: 1
      config: {protocol.checkpoints: [100, 500, 1000, 5000, 10000], protocol.eval_episodes: 100, protocol.accuracy_window: 100}
    published_checkpoints:
      source: "BSc thesis sec. 7.1, Table 6 'Experimental results over various iterations' (time printed as min.sec)"
      rows:
      - {theta: 0.05, phi: 0.05, episodes: 100, reward: 720, accuracy: 72.00, time: "0.14"}
      - {theta: 0.05, phi: 0.05, episodes: 500, reward: 3595, accuracy: 71.90, time: "1.20"}
      - {theta: 0.05, phi: 0.05, episodes: 1000, reward: 7213, accuracy: 72.13, time: "2.31"}
      - {theta: 0.05, phi: 0.05, episodes: 5000, reward: 31146, accuracy: 62.29, time: "14.45"}
      - {theta: 0.05, phi: 0.05, episodes: 10000, reward: 72283, accuracy: 72.30, time: "29.14"}
      - {theta: 0.10, phi: 0.10, episodes: 100, reward: 623, accuracy: 62.30, time: "0.12"}
      - {theta: 0.10, phi: 0.10, episodes: 500, reward: 3157, accuracy: 63.14, time: "1.11"}
      - {theta: 0.10, phi: 0.10, episodes: 1000, reward: 6302, accuracy: 63.02, time: "2.10"}
      - {theta: 0.10, phi: 0.10, episodes: 5000, reward: 31465, accuracy: 62.93, time: "11.40"}
      - {theta: 0.10, phi: 0.10, episodes: 10000, reward: 62919, accuracy: 62.92, time: "27.45"}
      - {theta: 0.15, phi: 0.15, episodes: 100, reward: 563, accuracy: 56.30, time: "0.10"}
      - {theta: 0.15, phi: 0.15, episodes: 500, reward: 2811, accuracy: 56.22, time: "0.52"}
      - {theta: 0.15, phi: 0.15, episodes: 1000, reward: 5636, accuracy: 56.36, time: "1.58"}
      - {theta: 0.15, phi: 0.15, episodes: 5000, reward: 28907, accuracy: 57.81, time: "8.54"}
      - {theta: 0.15, phi: 0.15, episodes: 10000, reward: 56180, accuracy: 56.18, time: "17.28"}
      - {theta: 0.05, phi: 0.10, episodes: 100, reward: 634, accuracy: 63.40, time: "0.13"}
      - {theta: 0.05, phi: 0.10, episodes: 500, reward: 3127, accuracy: 65.54, time: "1.17"}
      - {theta: 0.05, phi: 0.10, episodes: 1000, reward: 6258, accuracy: 62.58, time: "2.26"}
      - {theta: 0.05, phi: 0.10, episodes: 5000, reward: 31340, accuracy: 62.68, time: "12.57"}
      - {theta: 0.05, phi: 0.10, episodes: 10000, reward: 62744, accuracy: 62.74, time: "22.12"}
      - {theta: 0.10, phi: 0.05, episodes: 100, reward: 734, accuracy: 73.40, time: "0.14"}
      - {theta: 0.10, phi: 0.05, episodes: 500, reward: 3630, accuracy: 72.60, time: "1.12"}
      - {theta: 0.10, phi: 0.05, episodes: 1000, reward: 7279, accuracy: 72.79, time: "2.28"}
      - {theta: 0.10, phi: 0.05, episodes: 5000, reward: 36317, accuracy: 72.63, time: "12.33"}
      - {theta: 0.10, phi: 0.05, episodes: 10000, reward: 72783, accuracy: 72.78, time: "23.40"}
      - {theta: 0.00, phi: 0.15, episodes: 100, reward: 555, accuracy: 55.50, time: "0.10"}
      - {theta: 0.00, phi: 0.15, episodes: 500, reward: 2783, accuracy: 55.66, time: "0.51"}
      - {theta: 0.00, phi: 0.15, episodes: 1000, reward: 5578, accuracy: 55.78, time: "1.44"}
      - {theta: 0.00, phi: 0.15, episodes: 5000, reward: 27951, accuracy: 55.90, time: "9.44"}
      - {theta: 0.00, phi: 0.15, episodes: 10000, reward: 55859, accuracy: 55.86, time: "17.44"}
      - {theta: 0.15, phi: 0.00, episodes: 100, reward: 922, accuracy: 92.20, time: "0.19"}
      - {theta: 0.15, phi: 0.00, episodes: 500, reward: 4590, accuracy: 91.80, time: "1.28"}
      - {theta: 0.15, phi: 0.00, episodes: 1000, reward: 9200, accuracy: 92.00, time: "3.26"}
      - {theta: 0.15, phi: 0.00, episodes: 5000, reward: 45931, accuracy: 91.86, time: "13.50"}
      - {theta: 0.15, phi: 0.00, episodes: 10000, reward: 91709, accuracy: 91.71, time: "28.11"}
    published_overall:
      source: "BSc thesis sec. 7.1, Table 5 'Overall results for 10e3 episodes' (time printed as min.sec)"
      rows:
      - {theta: 0.05, phi: 0.05, reward: 72728, time: "29.14", accuracy: 70.12}
      - {theta: 0.10, phi: 0.10, reward: 62919, time: "27.45", accuracy: 62.86}
      - {theta: 0.15, phi: 0.15, reward: 56180, time: "17.28", accuracy: 56.57}
      - {theta: 0.05, phi: 0.10, reward: 62744, time: "22.12", accuracy: 63.39}
      - {theta: 0.10, phi: 0.05, reward: 72783, time: "23.4", accuracy: 72.84}
      - {theta: 0.00, phi: 0.15, reward: 55859, time: "17.44", accuracy: 55.74}
      - {theta: 0.15, phi: 0.00, reward: 91709, time: "28.11", accuracy: 91.91}

  # The same sweep with the BSc thesis's PPO settings (agent preset ppo_seed), and the LQR
  # baseline (what a classical controller reaches); both beside the same published tables.
  - name: ppo_angle_sweep_thesis
    protocol: angle_sweep
    description: "PPO with the BSc settings (`ppo_seed` preset) per start (theta, phi)"
    published_from: ppo_angle_sweep
    scales:
      full: []
      smoke: ["repeats=1", "protocol.checkpoints=[2,4]", "protocol.max_episodes=4", "protocol.max_steps=2000", "protocol.eval_episodes=2", "protocol.accuracy_window=2"]
  - name: lqr_angle_sweep
    protocol: angle_sweep
    description: "LQR baseline (bang-bang on the linearised model) per start (theta, phi)"
    published_from: ppo_angle_sweep
    scales:
      full: []
      smoke: ["repeats=1", "protocol.checkpoints=[2,4]", "protocol.max_episodes=4", "protocol.max_steps=2000", "protocol.eval_episodes=2", "protocol.accuracy_window=2"]
