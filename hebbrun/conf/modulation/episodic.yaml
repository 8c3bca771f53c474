# Episodic modulation of the cart-pole agent (eqs. 5-7..5-9; hebbrun/modulation/episodic.py): m = 1 - steps/200
name: episodic
# Steps of a perfect episode: R = steps_alive / perfect_steps (eq. 5-7)
perfect_steps: 200
# none: m = 1 - R (eq. 5-9, the thesis); optimum: m = R - 1; running_mean: m = R - Rbar (docs/cartpole.md)
baseline: none
# running_mean: Rbar <- Rbar + rate * (R - Rbar) after each episode (1.0: the previous episode's R)
baseline_rate: 0.1
