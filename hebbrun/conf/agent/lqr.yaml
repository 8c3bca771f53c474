# Bang-bang LQR baseline for the pendulum envs (hebbrun/agents/lqr.py): gains of the
# linearised model sampled at the env's tau (discrete Riccati equation by iteration),
# action = sign of the LQR force. No learning: protocols evaluate it only.
name: lqr
q: [1.0, 1.0, 100.0, 1.0, 100.0, 1.0]   # state cost diagonal (x, x', theta, theta', phi, phi')
r: 1.0                                   # force cost (1.0 balanced best of 0.01..100 with bang-bang)
max_iterations: 100000
tolerance: 1.0e-10
