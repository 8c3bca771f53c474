# Train, reset the car, evaluate with learning off (MSc 2-2-4, the author's own experiment)
name: train_eval
train_ticks: 12000  # training phase (thesis: 12,000)
eval_ticks: 10000   # evaluation phase, learning off (thesis: 10,000)
record_repeats: 1   # keep evaluation trajectories of the first N repeats in artifacts/
