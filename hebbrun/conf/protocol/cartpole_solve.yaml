# Episodes until CartPole is solved (MSc 5-2; hebbrun/protocols/cartpole_solve.py)
name: cartpole_solve
max_episodes: 1000  # budget per run
window: 100         # consecutive episodes the criterion looks at
threshold: 195.0    # return (steps alive) to reach
criterion: mean     # mean: window mean >= threshold (gym); all: every episode (thesis wording)
