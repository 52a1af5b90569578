# Yu et al.'s setting (paper_static.yaml) learned with the actor's yaw as a unit vector
# (cos, sin) instead of the paper's tanh fraction of pi: the same env, rewards, networks and
# exploration noise, but no seam at +-180 deg in what the actor must output (docs/learning.md).
extends: paper_static.yaml
algo:
  yaw_encoding: vector
