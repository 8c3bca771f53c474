# Global-reward modulation (eqs. 3-1..3-6; hebbrun/modulation/global_reward.py): m_k = tanh(gain*(r_{k+N}-r_k)/N)
name: global_reward
# Particular reward: auto (car: eq. 5-1, cart-pole: eq. 5-5) | distance_speed | front_distance | state_norm
reward: auto
# N: horizon of the global reward; the sample of tick k is learned at tick k+N
horizon: 5
# gamma: gain of the tanh regularisation (eq. 3-6)
gain: 2.0
# delayed = eqs. 3-1..3-4 (sample k learned at tick k+N with r_{k+N} - r_k) | immediate = the
# appendix code / Algorithm 2 (sample k learned at once with the trailing change r_{k+1} - r_{k+1-N})
credit: delayed
# Eq. 5-1 weight of the front distance d_k = 1 - y_k[5]
distance_weight: 1.3
# Eq. 5-1 weight of the speed s_k = |(speed_x, speed_y)|
speed_weight: 0.3
# Eq. 5-6 weights w_r of the cart-pole state (x, x_dot, theta, theta_dot)
state_weights: [0.1, 0.1, 1.3, 0.1]
