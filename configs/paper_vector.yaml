# The paper's system (paper.yaml, mobile devices) learned with the actor's yaw as a unit vector
# (cos, sin) instead of the paper's tanh fraction of pi; everything else as in paper.yaml
# (docs/learning.md, "Yaw encoding").
extends: paper.yaml
algo:
  yaw_encoding: vector
