# Issue 50: persistent missions. The device-choosing learner's env (association.yaml: the main table's mobile network,
# association learned, the data objective) flown for an hour on batteries of about a third of the energy a UAV draws
# in it (the data-greedy planner at V_max draws 612 kJ a UAV in 3600 s unlimited), with one charging base at the
# area's centre and the devices' ages tracked. Train one run with
#   python -m marl_uav.experiment.choice_train configs/missions.yaml runs/missions --set env.num_uavs=2
# benchmarks/missions.py runs every cell (docs/results-missions.md).
extends: association.yaml
env:
  mission_s: 3600.0
  battery_j: 200000.0       # a third of 612 kJ
  charge_power_w: 1000.0    # a full charge in 200 s
  ages: true
