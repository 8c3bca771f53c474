# No modulation (hebbrun/modulation/none.py): m = 0, the Hebbian layer never changes (ablation arm)
name: none
