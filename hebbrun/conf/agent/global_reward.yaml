# Global-reward car agent (thesis Algorithm 2; hebbrun/agents/global_reward.py): raahn with 2 outputs,
# steering + acceleration (needs env.controls=2); pair with modulation=global_reward
name: global_reward
# eta of the modulated Hebbian rule (eq. 2-12)
learning_rate: 1.0
# Output noise U(-a, a) added to the logistic output (the features get none)
output_noise: 0.1
# Keep the output noise when learning is off (evaluation)
eval_output_noise: true
# Weight noise xi ~ U(-a, a) per weight of each Hebbian step (eq. 2-12; the autoencoder gets none)
weight_noise: 0.1
# Weights of both layers are capped at +-weight_cap
weight_cap: 10.0
# Initial weights: uniform = U(+-sqrt(6/(n_in+n_out))) (net3.py), normal = N(0, 1) (Algorithm 1)
init: uniform
# Autoencoder features (hidden neurons)
features: 5
# alpha of the autoencoder update (eq. 2-11)
autoencoder_rate: 0.1
# Novelty buffer capacity (experiences)
buffer_capacity: 500
# k of the novelty score: sum of the distances to the k nearest other experiences
novelty_neighbours: 20
# Distinct random buffer samples the autoencoder trains on per tick
samples_per_tick: 20
