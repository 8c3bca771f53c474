# Cart-pole sign network, small steps (docs/cartpole.md): the thesis network with eta = 0.1 instead of 1.0
name: sign_net
# Hidden layer sizes (sign activations, +-1)
hidden: [12, 24]
# eta: each recorded sample changes a weight by +-eta*m (sign rule)
learning_rate: 0.1
# Output noise U(-a, a) on the logistic output before rounding to the action
output_noise: 0.1
# Keep the output noise when learning is off (evaluation)
eval_output_noise: true
# Weight noise U(-a, a) per weight and episode, one value per layer (net3.py: 0, 0, 0.1)
weight_noise: [0.0, 0.0, 0.1]
# Weights are capped at +-weight_cap
weight_cap: 10.0
# Initial weights: normal = N(0, 1) (net3.py Agent, the 4-12-24-1 network), uniform = U(+-sqrt(6/(n_in+n_out)))
init: normal
# Feed the eq. 5-3 preprocessed state instead of the raw state
preprocess: false
# sequential: the episode's samples one after the other, cap and weight noise after each (net3.py Agent.train); sum: summed update
episode_update: sequential
# Which layers learn (input->h1, h1->h2, h2->output)
learn_layers: [true, true, true]
