# Issue 15's learner search, round 9, on top of the tuned preset's draft (configs/paper_static_tuned.yaml,
# round 8's straight-at-the-target learner), seed 0, 300 episodes. Round 8 validated between -384045 and
# -390887 (final), -1.6 % against the line on average from 50 episodes on: its final policy flies 12.26 m/s
# with a spread of 1.26 m/s where the line flies 13 (python benchmarks/against_line.py RUN). At gamma 0.9 with w_ec x 0.6 the learner's discounted return is flat between
# 12.5 and 13 m/s (-3553.1 against -3553.3: docs/learner-search.md, round 3), so its critic cannot tell
# those speeds apart; at gamma 0.95 13 m/s is 0.25 % above 12.5 m/s. The second trial puts TD3's three
# changes on the preset, against an actor that follows the critic's errors. The search reads eval.csv
# (validation) only. Resume with the same command:
#   python -m marl_uav.sweep configs/sweeps/learner_search_r9.yaml --out ~/sweeps/learner_search_r9 --workers 2
base: ../paper_static_tuned.yaml
episodes: 300
trials:
  - {algo.gamma: 0.95}
  - {algo.twin_critics: true, algo.target_noise: 0.2, algo.policy_delay: 2}
