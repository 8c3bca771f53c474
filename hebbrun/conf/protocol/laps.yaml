# Fresh agent per run, learning on for `ticks` ticks; laps and crashes per run (MSc 2-2-4)
name: laps
ticks: 10000        # ticks per run (thesis: 10,000)
learning: true      # learning on during the run
record_repeats: 1   # keep trajectories of the first N repeats in artifacts/ (replays)
