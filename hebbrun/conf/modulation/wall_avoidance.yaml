# Wall-avoidance modulation of novelty-RAAHN (eqs. 2-13, 2-14; hebbrun/modulation/wall_avoidance.py)
name: wall_avoidance
# code = the thesis appendix / RAAHN logic (published laps); equation = eqs. 2-13, 2-14 as printed
variant: code
# Theta_max of eq. 2-14: the largest heading change per tick, degrees
max_turn: 2.0
