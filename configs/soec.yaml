# Thesis section 5.3, P_SOEC: weights that favour saving the UAV's energy over the data rate,
# {w_dc, w_ec} = {1, 100}; w_eh = 100 and w_aux = 1 as in every preset.
extends: paper.yaml
env:
  weights: [1.0, 100.0, 100.0, 1.0]
