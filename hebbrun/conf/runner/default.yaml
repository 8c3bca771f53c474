# Where results go (relative paths resolve against the directory hebbrun was started in)
results_dir: results
# Worker processes; repeats of an arm are split into contiguous batches over them
workers: 1
# Largest batch of repeats simulated together in one process (0: all repeats of an arm)
batch_size: 0
# Path of an unfinished run folder to complete (re-runs only missing (arm, repeat) pairs)
resume: null
# Print the jobs and the ticks they would simulate, then exit
dry_run: false
# tqdm progress bars
progress: true
