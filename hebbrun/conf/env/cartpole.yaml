# gymnasium's CartPole used as is (hebbrun/envs/cartpole.py); v0 = 200-step episodes as in the thesis
name: cartpole
gym_id: CartPole-v0   # gymnasium id (CartPole-v1: 500 steps)
