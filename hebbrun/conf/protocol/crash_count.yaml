# Episodes until a crash-free episode (MSc 5-2, Figs. 5-2 and 5-3)
name: crash_count
min_ticks: 2500       # an episode lasts at least this long; a later crash ends it at once
success_ticks: 10000  # this many crash-free ticks = success; learning stops, laps recorded
max_episodes: 50      # cap on episodes per run
record_repeats: 1     # keep the last episode's trajectory of the first N repeats
