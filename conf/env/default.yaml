# The target-tracking environment (attn/TargetTracking-v0). Defaults: the paper's
# single-target training setting. Every key is a TargetTrackingEnv constructor argument.
num_targets: 1
q: 0.5            # true target noise constant
q_b: null         # belief noise constant; null = q (as the reference code does)
nu_max: 3.5       # target speed cap [m/s]
frozen: false     # targets stay still until first observed (evaluation episodes)
a2b_dist: [5.0, 20.0]         # agent -> belief distance [m]
a2b_angle: [-3.141592653589793, 3.141592653589793]
b2t_dist: [0.0, 20.0]         # belief -> target distance [m]
b2t_angle: [-1.5707963267948966, 1.5707963267948966]   # far half-disc beyond the belief
blocked: null     # null: any; true: belief and target occluded; false: both in line of sight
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
