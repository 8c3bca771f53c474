# Episodes of fixed length, car reset each episode, agent kept; mean reward per episode (MSc Fig. 5-1)
name: convergence
episodes: 15            # thesis: 15
ticks_per_episode: 1200 # thesis: 1,200
