# Yu et al. (2021), whose published code trained on stationary devices: the paper's system
# without mobility. Their trained logs are the reference of SPEC section 5.
extends: paper.yaml
env:
  mobile_devices: 0
