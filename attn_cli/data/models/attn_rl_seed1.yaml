commands:
- attn train seed=1 agent=attn_rl num_envs=16 episode_mix.navigation=0.33 episode_mix.discovery=0.33
  total_steps=2000000 eval_every=200000 eval_episodes=50 threads=1 resume=auto
num_targets: 1
model_step: 2000896
validation_score: null
summary:
  agent: attn_rl
  algo: ppo
  best_online_return: 1.0740843343277713
  best_score: 0.8111689397196233
  episodes: 20000
  mean_return_last_100: -7.12422833425785
  model: attn_rl_seed1.pt
  model_step: 2000896
  num_envs: 16
  seed: 1
  select: best
  status: finished
  steps: 2000896
  updates: 977
  wall_s: 2848.6253318210074
  shipped_from: last.pt
config:
  agent:
    algo: ppo
    anneal_lr: true
    clip_coef: 0.2
    clip_vloss: true
    collision_input: false
    collision_shaping: 4.0
    count_bonus: 0.01
    count_bonus_scope: out_of_sight
    ent_coef: 0.01
    ent_coef_end: null
    gae_lambda: 0.95
    gamma: 0.99
    geodesic_shaping: 0.0
    hiddens:
    - 512
    - 512
    - 512
    layer_norm: false
    lr: 0.00025
    max_grad_norm: 0.5
    name: attn_rl
    norm_adv: true
    normalize_features: true
    num_minibatches: 8
    num_steps: 128
    ortho_init: true
    reward_norm: true
    reward_norm_clip: 10.0
    target_kl: null
    test_eps: 0.05
    update_epochs: 4
    vf_coef: 0.5
  checkpoint_every: 500
  collision_cost: 0.02
  dagger_rounds: 0
  dagger_steps: null
  demo_steps: 0
  device: cpu
  env:
    a2b_angle:
    - -3.141592653589793
    - 3.141592653589793
    a2b_dist:
    - 5.0
    - 20.0
    b2t_angle:
    - -1.5707963267948966
    - 1.5707963267948966
    b2t_dist:
    - 0.0
    - 20.0
    blocked: null
    collision_penalty: 1.0
    collision_window: reference
    episode_length: 100
    fov_deg: 120.0
    frozen: false
    im_size: 25
    init_cov: 30.0
    margin: 1.0
    nu_max: 3.5
    num_targets: 1
    q: 0.5
    q_b: null
    reward_c_mean: 0.1
    reward_c_std: 0.0
    sensor_b_sd: 0.01
    sensor_r_sd: 0.2
    sensor_range: 10.0
    target_margin: 1.0
    target_repulsion: true
    visit_decay_base: 0.7
    zeta_nu_bar: 3.5
  episode_mix:
    discovery: 0.33
    in_sight: 0.0
    navigation: 0.33
  eval_episodes: 50
  eval_every: 200000
  eval_tasks: auto
  frozen_fraction: null
  map:
    name: dynamic
  n_jobs: 1
  num_envs: 16
  pretrain_steps: 0
  pretrain_td: true
  progress: false
  resume: outputs/train/attn_rl_2m/seed1
  seed: 1
  select: best
  snapshots: true
  stop_at: null
  teacher: null
  teacher_fraction: 0.0
  teacher_labels: false
  teacher_memory: true
  teacher_options: {}
  tensorboard: true
  threads: 1
  total_steps: 2000000
