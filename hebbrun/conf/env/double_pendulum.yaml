# Inverted double pendulum on a cart (hebbrun/envs/double_pendulum.py; DESIGN.md section 6).
# Defaults: BSc thesis Table 4 with uniform rods (its printed I = 3.33e-3 contradicts its own
# 0.2 kg, 0.5 m rods; I = m l^2 / 12 = 4.17e-3 here). SI units, angles in radians.
name: double_pendulum
id: hebbrun/DoublePendulumCart-v0
cart_mass: 1.0
rod_mass: 0.2          # each rod
rod_length: 0.5        # each rod
rod_inertia: null      # about the rod's centre of mass; null = m * l^2 / 12
gravity: 9.81
force: 10.0            # actions {0: -force, 1: +force}
tau: 0.02              # control interval (s)
integrator: rk4        # rk4 | semi_implicit_euler
substeps: 4            # integration steps per control interval (4 x RK4: energy error 2.5e-5 over 1 s)
dynamics: nonlinear    # nonlinear | linear (small-angle model)
x_threshold: 2.4       # terminate when |x| > 2.4 m
angle_threshold_deg: 12.0  # terminate when |theta| or |phi| > 12 degrees
horizon: 500           # truncate after 500 steps
theta0: 0.0            # start angle of the lower rod (rad, from upright, + towards +x)
phi0: 0.0              # start angle of the upper rod (absolute)
start_noise: 0.01      # U(-noise, noise) added to every state component at reset
thesis_bug: false      # true: accelerations at the constant start angles, as the BSc code does
