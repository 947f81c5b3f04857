commands:
- attn train seed=0 agent.dueling=true teacher_fraction=0.5 agent.demo_margin=0.8
  agent.demo_loss=cross_entropy teacher_memory=false agent.collision_input=true pretrain_td=false
  dagger_rounds=2 total_steps=500 agent.mirror=0.5 agent.collision_margin=4 teacher=search
  demo_steps=120000 dagger_steps=40000 pretrain_steps=40000 +teacher_options.discount_dist=5
  +teacher_options.edge_cost=0.5 episode_mix.discovery=0.3 resume=auto threads=1
num_targets: 1
model_step: 0
validation_score: 0.867680680338517
summary:
  agent: attn
  algo: adfq
  best_online_return: null
  best_score: 0.867680680338517
  episodes: 5
  mean_return_last_100: -21.788794963876303
  model: attn_seed0.pt
  model_step: 0
  seed: 0
  select: best
  status: finished
  steps: 500
  wall_s: 19.16931852000016
config:
  agent:
    advantage_learning: 0.0
    algo: adfq
    batch_size: 32
    buffer_size: 5000
    collision_input: true
    collision_margin: 4
    demo_loss: cross_entropy
    demo_margin: 0.8
    demo_weight: 1.0
    dueling: true
    eps_end: 0.02
    eps_fraction: 0.1
    eps_start: 1.0
    gamma: 0.99
    grad_clip: 10.0
    gradient_steps: 1
    hiddens:
    - 512
    - 512
    - 512
    init_mean: 1.0
    init_sd: 10.0
    learning_starts: 500
    lr: 0.001
    mirror: 0.5
    n_step: 1
    name: attn
    noise: 0.01
    normalize_features: true
    per_alpha: 0.6
    per_beta0: 0.4
    per_eps: 1.0e-06
    prioritized: true
    reward_centering: 0.0
    reward_centering_mode: simple
    sd_max: 100000.0
    target_update_freq: 500
    test_eps: 0.05
    thompson: independent
    train_freq: 1
    varth: 0.01
  checkpoint_every: 500
  collision_cost: 0.02
  dagger_rounds: 2
  dagger_steps: 40000
  demo_steps: 120000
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
    discovery: 0.3
    in_sight: 0.0
    navigation: 0.0
  eval_episodes: 50
  eval_every: 2500
  eval_tasks: auto
  frozen_fraction: null
  map:
    name: dynamic
  n_jobs: 1
  pretrain_steps: 40000
  pretrain_td: false
  progress: false
  resume: null
  seed: 0
  select: best
  snapshots: true
  stop_at: null
  teacher: search
  teacher_fraction: 0.5
  teacher_labels: false
  teacher_memory: false
  teacher_options:
    discount_dist: 5
    edge_cost: 0.5
  tensorboard: true
  threads: 1
  total_steps: 500
