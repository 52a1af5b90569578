# The paper's system (thesis, SPEC sections 1-2): one UAV, 100 devices of which 30 move.
# Every field of marl_uav.config.EnvConfig, with its unit; the other configs extend this file.
env:
  # --- UAVs and mission
  num_uavs: 1                           # number of UAVs N (1 = the paper's system)
  area_width_m: 400.0                   # [m] area width X
  area_height_m: 400.0                  # [m] area height Y
  altitude_m: 10.0                      # [m] flight altitude H of every UAV
  max_speed_mps: 20.0                   # [m/s] maximum speed V_max
  slot_s: 1.0                           # [s] decision slot dt
  mission_s: 600.0                      # [s] mission length T; the episode is truncated once t >= T
  max_cycles: null                      # [steps] also truncate after this many steps (PettingZoo's max_cycles)
  start_box_m: [100.0, 300.0]           # [m] UAVs start uniformly in [lo, hi) x [lo, hi)
  # --- Devices and traffic (eqs 3.1-3.3, section 3.4)
  num_devices: 100                      # number of IoT devices J
  device_margin_m: 10.0                 # [m] devices lie uniformly in [m, X-m) x [m, Y-m)
  layout: fixed                         # 'fixed': one device map for all episodes (paper); 'per_episode': new each reset
  layout_seed: 0                        # seed of the device map when layout is 'fixed'
  device_layout: uniform                # 'uniform': devices uniform in the area (paper); 'clustered': hotspots
  clusters: 4                           # number of hotspots of the clustered layout
  cluster_spread_m: 20.0                # [m] standard deviation of a device's offset from its hotspot
  arrival_rates_pps: [4.0, 8.0, 15.0, 20.0]  # [packets/s] Poisson rate classes lambda; each device draws one
  buffer_capacity_packets: 5000.0       # [packets] buffer capacity L_max
  initial_buffer_max_packets: 500       # [packets] L_j(0) is a uniform integer in [0, this)
  full_buffer_bits: 1e7                 # [bit] data size Q of a full buffer
  mobile_devices: 30                    # size of the fixed subset of devices that move (0 = static)
  mobility_interval_s: 10.0             # [s] mobile devices step every this many seconds
  mobility_step_x_m: 4.0                # [m] a step is uniform in [-sx, sx] along x
  mobility_step_y_m: 8.0                # [m] a step is uniform in [-sy, sy] along y
  # --- Coverage
  dc_radius_m: 10.0                     # [m] horizontal radius D_dc of data collection
  eh_radius_m: 30.0                     # [m] horizontal radius D_eh of energy transfer
  # --- Radio: channel and uplink rate (eqs 3.5-3.8, 3.12)
  bandwidth_hz: 1e6                     # [Hz] uplink bandwidth W
  uplink_power_w: 1e-5                  # [W] device transmit power P_u (-20 dBm)
  downlink_power_w: 10.0                # [W] UAV power-transfer transmit power P_d (40 dBm)
  noise_power_w: 1e-12                  # [W] noise power sigma^2 at the UAV (-90 dBm)
  ref_gain: 0.001                       # channel power gain gamma0 at 1 m (-30 dB)
  path_loss_exponent: 2.3               # path-loss exponent alpha
  nlos_attenuation: 0.2                 # extra NLoS attenuation mu, in [0, 1]
  los_a: 10.0                           # LoS-probability constant a
  los_b: 0.6                            # [1/deg] LoS-probability constant b
  # --- Non-linear energy harvesting (eq 3.9)
  eh_max_power_w: 9.079e-6              # [W] maximum harvested DC power M
  eh_steepness_per_w: 47083.0           # [1/W] logistic steepness c
  eh_offset_w: 2.9e-6                   # [W] logistic offset d
  # --- Rotary-wing propulsion (eq 3.4, Zeng et al. 2019)
  blade_power_w: 79.86                  # [W] blade profile power in hover P0
  induced_power_w: 88.63                # [W] induced power in hover Pi
  tip_speed_mps: 120.0                  # [m/s] rotor blade tip speed U_tip
  induced_velocity_mps: 4.03            # [m/s] mean rotor induced velocity in hover v0
  fuselage_drag_ratio: 0.6              # fuselage drag ratio d0
  air_density_kgpm3: 1.225              # [kg/m^3] air density rho
  rotor_solidity: 0.05                  # rotor solidity s
  rotor_area_m2: 0.503                  # [m^2] rotor disc area A
  # --- Reward (SPEC section 2)
  weights: [100.0, 100.0, 5.0, 1.0]     # [w_dc, w_eh, w_ec, w_aux] of the scalar reward w . r
  include_hover_energy: false           # charge hover energy in r_ec (metrics always count it)
  team_reward: false                    # give every UAV the sum of the UAVs' reward vectors (-5 N_d once)
  aux_distance_coef: 100.0              # r_aux -= coef (|dx/X| + |dy/Y|)
  aux_rejected_coef: 10.0               # r_aux -= coef N_f
  aux_overflow_coef: 5.0                # r_aux -= coef N_d
  aux_hover_bonus: 500.0                # r_aux += bonus on a step where a hover starts
  aux_collision_coef: 100.0             # r_aux -= coef per near collision of a UAV that acted (N > 1)
  objective: paper                      # 'paper': the thesis' reward (SPEC section 2); 'data': Mbit, uJ, -kJ, -collisions a step
  data_weights: [1.0, 0.01, 1.0, 1.0]   # [Mbit per Mbit, per uJ, per kJ, per near collision] of the 'data' objective
  # --- N UAVs (SPEC section 3); these defaults keep num_uavs = 1 the paper's system
  arrival_check: endpoint               # 'endpoint': slot ends within D_dc (paper); 'segment': path passes within it
  interference: none                    # 'none': orthogonal uplinks; 'co_channel': SINR over concurrent uplinks
  safety_distance_m: 5.0                # [m] UAVs closer than this (3-D distance) after a slot nearly collide
  hover_release: slot                   # 'slot': freed at the slot's end (idles); 'exact': next move starts at the upload's end
  # --- Future-work options (thesis Conclusion; docs/model.md): 3-D flight, association, channels
  flight: 2d                            # '2d': fixed altitude (paper); '3d': the action also sets a climb rate
  max_climb_mps: 5.0                    # [m/s] 3-D: climb rate = action * this, up or down
  altitude_min_m: 10.0                  # [m] 3-D: lowest altitude; a climb past it is clipped
  altitude_max_m: 100.0                 # [m] 3-D: highest altitude; a climb past it is clipped
  weight_n: 20.0                        # [N] 3-D: UAV weight W (Zeng et al. 2019); climbing costs W * climb rate
  association: priority                 # target rule: 'priority' (paper), 'nearest' unserved (tour), 'learned' scores
  candidates_k: 8                       # 'learned' association: each UAV observes and scores its K nearest devices
  num_channels: 1                       # orthogonal uplink channels C, each of bandwidth W
  channel_choice: fixed                 # 'fixed': UAV i uses channel i mod C; 'learned': the action scores channels
  # --- Persistent missions (docs/model.md): batteries, charging bases, the age of the data
  battery_j: null                       # [J] each UAV's battery; null: unlimited (paper): energy is a price, never a limit
  bases_m: []                           # [m] the charging bases' (x, y); []: num_bases on a grid of the area
  num_bases: 1                          # with bases_m empty: bases at the centres of a near-square grid (1: the centre)
  base_radius_m: 5.0                    # [m] a UAV lands when it ends a slot at speed 0 this close to a base
  recharge: charge                      # 'charge': to full at charge_power_w; 'swap': a full battery in swap_s
  charge_power_w: 1000.0                # [W] 'charge': a base's charging power
  swap_s: 60.0                          # [s] 'swap': how long a swap keeps the UAV on the base
  lost_uav_penalty: 1000.0              # taken from r[3] of a UAV on the step it is lost (its battery empty)
  ages: false                           # track each device's age of information and buffer age
  age_price: 0.0                        # [Mbit/s^2] 'data' with ages: r[3] pays -this x mean age (s) x the step's s
