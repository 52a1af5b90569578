# Thesis section 5.3, P_SODR: weights that favour the sum data rate over energy consumption,
# {w_dc, w_ec} = {100, 1}; w_eh = 100 and w_aux = 1 as in every preset.
extends: paper.yaml
env:
  weights: [100.0, 100.0, 1.0, 1.0]
