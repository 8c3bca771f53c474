# Pure Hebbian car agent (DESIGN 3; hebbrun/agents/hebbian.py): 11 rangefinders -> 1 steering output
name: hebbian
# eta of the modulated Hebbian rule (eq. 2-12)
learning_rate: 1.0
# Output noise U(-a, a) added to the logistic output
output_noise: 0.1
# Keep the output noise when learning is off (evaluation)
eval_output_noise: true
# Weight noise xi ~ U(-a, a) per weight of each Hebbian step (eq. 2-12)
weight_noise: 0.1
# Weights are capped at +-weight_cap
weight_cap: 10.0
# Initial weights: uniform = U(+-sqrt(6/(n_in+n_out))) (net3.py), normal = N(0, 1) (Algorithm 1)
init: uniform
