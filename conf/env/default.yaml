# The target-tracking environment (attn/TargetTracking-v0): the simulator's constants. Every
# key is a TargetTrackingEnv constructor argument. The per-episode parameters (q, q_b, nu_max,
# frozen, a2b_dist, a2b_angle, b2t_dist, b2t_angle, blocked; env.KEY=VALUE in attn train and
# attn simulate) and their defaults, the paper's single-target training setting, are
# attn_cli.env.params.EpisodeParams, pulled in here.
defaults:
  - /schema/episode@_here_
  - _self_
num_targets: 1
episode_length: 100
im_size: 25
sensor_range: 10.0
fov_deg: 120.0
sensor_r_sd: 0.2
sensor_b_sd: 0.01
init_cov: 30.0
margin: 1.0
target_margin: 1.0
collision_window: reference   # reference (asymmetric 6x6 cells) | disc
target_repulsion: true
zeta_nu_bar: 3.5
reward_c_mean: 0.1
reward_c_std: 0.0
collision_penalty: 1.0
visit_decay_base: 0.7
