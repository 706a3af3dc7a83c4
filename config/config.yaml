# Default profile: a 2-core CPU laptop, `.venv/bin/snakemake --cores 2 all`.
# This file is complete; config/paper.yaml and config/test.yaml list only what
# they change and are merged over it (`--configfile config/paper.yaml`).
# Every key is described in workflow/schemas/config.schema.yaml; every choice
# the paper leaves open is explained in paper/PROTOCOL.md.

seed: 2026                       # master seed; every generator derives from it and an item's identity

sim:
  dt: 0.1                        # control step [s]; one action is held per step
  substeps: 2                    # RK4 steps per control step
  boats:                         # per-episode physical parameters, each uniform in [low, high]
    twin:
      mass: [8.0, 14.0]          # [kg]
      inertia: [0.6, 1.2]        # yaw moment of inertia [kg m^2]
      X_u: [2.0, 4.0]            # linear surge drag [N s/m]
      X_uu: [3.0, 6.0]           # quadratic surge drag [N s^2/m^2]
      Y_v: [6.0, 12.0]           # linear sway drag
      Y_vv: [8.0, 16.0]          # quadratic sway drag
      N_r: [0.8, 1.6]            # linear yaw drag [N m s]
      N_rr: [0.4, 1.2]           # quadratic yaw drag [N m s^2]
      thrust: [2.5, 4.0]         # force of one thruster at command 1 [N] (thrust scale)
      tau: [0.1, 0.4]            # actuator time constant [s]
    triangle:
      mass: [8.0, 14.0]
      inertia: [0.6, 1.2]
      X_u: [2.0, 4.0]
      X_uu: [3.0, 6.0]
      Y_v: [5.0, 10.0]
      Y_vv: [6.0, 12.0]
      N_r: [0.8, 1.6]
      N_rr: [0.4, 1.2]
      thrust: [2.5, 4.0]
      tau: [0.1, 0.4]
  flows:                         # ranges of the flow-instance parameters (formulas: src/flowmo/sim/flows.py)
    speed: [0.15, 0.45]          # characteristic speed U of every family but `none` [m/s]
    vortex:
      centre: [2.5, 7.5]         # each centre coordinate [m]
      core_radius: [1.5, 3.5]    # ring of peak speed [m]
    double_gyre:
      phase: [-1.0, 1.0]         # shift of the cell boundary [m]
    source_sink:
      centre: [2.5, 7.5]
      core_radius: [1.5, 3.0]
    source_sink_pair:
      midpoint: [3.5, 6.5]       # each coordinate of the pair's midpoint [m]
      separation: [3.0, 6.0]     # source-to-sink distance [m]
      core_radius: [1.2, 2.5]
    gradient:
      sharpness: [1.0, 3.0]      # k in (1 + tanh(k xi))/2
    shear:
      offset: [-2.0, 2.0]        # shift of the shear line from the centre [m]
      width: [1.0, 3.0]          # shear-layer width [m]
    turbulent_patch:
      eddies: 8                  # number of eddies
      centre: [3.0, 7.0]         # each coordinate of the patch centre [m]
      patch_radius: [1.5, 3.0]   # eddy centres lie within it [m]
      eddy_core: [0.6, 1.2]      # eddy core radius [m]
    random_fourier:
      modes: 8                   # stream-function modes
      wavelength: [2.5, 10.0]    # [m]

data:
  train_episodes: 1200           # paper: 2400
  test_episodes: 240             # paper: 480
  steps: 300                     # simulator steps per episode (T); T+1 states
  boats: {twin: 0.5, triangle: 0.5}     # morphology proportions
  flow_families:                 # relative weights of the ten families
    none: 1
    uniform: 1
    vortex: 1
    double_gyre: 1
    source_sink: 1
    source_sink_pair: 1
    gradient: 1
    shear: 1
    turbulent_patch: 1
    random_fourier: 1
  modes:                         # trajectory-generation mode proportions
    random_action: 0.2
    push_and_coast: 0.2
    passive_drift: 0.15
    goal_seeking: 0.25
    waypoint_following: 0.2
  random_action:                 # the random-action mode's commands (the paper names the mode, not its law)
    spectrum: piecewise          # piecewise: held commands uniform in [-1, 1]; coloured: blocks of coloured noise
    hold: [4, 20]                # piecewise: each command held 1/p steps on average, p per step, hold per episode
    block: 45                    # coloured: steps per block, each a mean uniform in [-1, 1] plus coloured noise
    spread: 0.6                  # coloured: the noise's standard deviation per step
    beta: 2.0                    # coloured: its power spectrum 1/f^beta along the block (the planner's law at
                                 # block 45, spread 0.6, beta 2: its horizon, init_std and noise_beta; PROTOCOL 25)
  pilot:                         # the closed-loop modes' pilot
    noise: [0.05, 0.3]           # the scale of its Ornstein-Uhlenbeck command noise, uniform per episode
    theta: 0.15                  # the noise's mean reversion per step
  initial:                       # initial state, each uniform in its range
    margin: 1.5                  # initial position in [margin, 10 - margin]^2 [m]
    surge: [-0.1, 0.6]           # u [m/s]
    sway: [-0.15, 0.15]          # v [m/s]
    yaw_rate: [-0.3, 0.3]        # r [rad/s]

render:
  size: 32                       # image side [px]; paper: 160 (32 px: 3.3x cheaper steps than 64 px, PROTOCOL 14)
  hull_scale: auto               # the hull drawn k times its size, or auto: as many pixels as at 160 px (PROTOCOL 7)

windows:
  horizon: 60                    # H, predicted steps; the history is fixed at 32 frames (flowmo.windows)

models:                          # architectures (parameter counts match the paper's within 1 %)
  encoder_channels: [32, 64, 64, 128]   # the shared CoordConv encoder's four stride-2 convolutions
  head_hidden: 128               # hidden width of the shared pose head
  flowmo:
    embed: 128                   # frame embedding
    z_dim: 112                   # object-motion state z_t
    c_dim: 8                     # ambient context c_t
    long_hidden: 64              # long-branch GRU width (read out linearly to c_t)
    transition_hidden: 344       # F: MLP [z, a] -> 344 -> 344 -> z
    drift_hidden: 264            # R: MLP [z, a, c] -> 264 -> 264 -> z
  lewm:
    embed: 256
    latent: 128
    predictor_hidden: 359        # predictor MLP [z, a] -> 359 x 3 -> z
    predictor_layers: 3
  rssm:
    embed: 128
    deter: 256                   # deterministic GRU state h
    stoch: 32                    # stochastic latent s (diagonal Gaussian)
    hidden: 266                  # prior and posterior MLP width
    free_nats: 1.0               # KL clamped below at 1 nat per step (free bits)
  tdmpc2:
    embed: 128
    latent: 128                  # SimNorm latent, 16 groups of 8
    hidden: 265                  # fusion and dynamics MLP width
    simnorm_group: 8

train:
  steps: 4000                    # AdamW steps; paper: 20,000 (the default chosen by the rule of PROTOCOL 18)
  batch: 32                      # windows per step; paper: 256
  pool: 65536                    # fixed pool of training windows; paper: 393,216
  lr: 3.0e-4
  warmup: 0                      # steps of linear learning-rate warm-up (0: none; the paper names no schedule)
  decay: none                    # none (constant) or cosine (to 10 % of lr at the last step)
  weight_decay: 0.01             # AdamW's default
  grad_clip: 10.0                # max gradient norm (0: off)
  loss:
    position: 1.0                # lambda_p
    heading: 2.0                 # lambda_theta
    current: 1.0                 # current-pose reconstruction
    delta: 0.5                   # motion deltas
    kl: 1.0                      # rssm's KL weight
    position_scale: 2.887        # metres per unit of position in the loss: positions standardized, 10 / sqrt(12) (PROTOCOL 10, 18)
  checkpoint_every: 100          # steps between resume checkpoints (a multiple of log_every)
  log_every: 10                  # steps per metrics row
  device: auto                   # auto (cuda if available), cpu or cuda
  micro_batch: auto              # windows per micro-batch (0: the whole batch; auto: halve on CUDA out of memory)
  precision: fp32                # fp32 (the paper's), tf32 or bf16 (autocast); see paper/PROTOCOL.md section 10
  seeds: [0]                     # training seeds: each model trained, evaluated and planned once per seed (0 first:
                                 # the run the tables and figures show); config/seeds.yaml: three (PROTOCOL 22)
  from: null                     # null: train; a reference folder (config/from-reference.yaml: reference/default):
                                 # the training rules install its models, each checked against its manifest's sha256

eval:
  windows: 2048                  # held-out windows from test episodes, the same for every model; paper: 16,384
  batch: 256                     # windows per inference chunk
  bootstrap: 1000                # resamples of the 95 % bootstrap interval over episodes
  probe_alphas: [-4, 8, 25]      # probes' ridge penalties, logspace(low, high, count): the grid of their
                                 # CV grouped by episode, a chosen edge refused unless flat there (PROTOCOL 11)

ood:                             # flows outside the training distribution: test splits that are evaluated, never
                                 # trained on, each changing one thing against sim.flows (PROTOCOL 23)
  splits:
    stronger:                    # flow speed beyond the training range, every family that has a speed
      episodes: 240              # generated like the test split (boats, modes, steps); paper: 480
      windows: 2048              # evaluation windows drawn from them; paper: 16,384
      families: [uniform, vortex, double_gyre, source_sink, source_sink_pair, gradient, shear, turbulent_patch,
                 random_fourier]
      flows: {speed: [0.45, 0.75]}          # over sim.flows; training: [0.15, 0.45]
    sharper:                     # spatial scales below the training ranges, at the training speeds
      episodes: 240
      windows: 2048
      families: [vortex, source_sink, source_sink_pair, gradient, shear, turbulent_patch, random_fourier]
      flows:
        vortex: {core_radius: [0.6, 1.5]}             # training: [1.5, 3.5]
        source_sink: {core_radius: [0.6, 1.5]}        # [1.5, 3.0]
        source_sink_pair: {core_radius: [0.5, 1.2]}   # [1.2, 2.5]
        gradient: {sharpness: [3.0, 9.0]}             # [1.0, 3.0]: the transition 5/k m wide, narrower
        shear: {width: [0.3, 1.0]}                    # [1.0, 3.0]
        turbulent_patch: {eddy_core: [0.25, 0.6]}     # [0.6, 1.2]
        random_fourier: {wavelength: [1.5, 2.5]}      # [2.5, 10.0]

plan:                            # downstream planning grid: 8 methods x 2 boats x tasks x flow families
  episodes: 2                    # per cell, the same for every method; paper: 50
  tasks: [reach, station_keeping, square, zigzag]
  flows: [none, uniform, vortex, double_gyre, source_sink, source_sink_pair, gradient, shear, turbulent_patch,
          random_fourier]
  device: auto                   # learned cells: auto (cuda if available; with rollout onnxruntime the CPU),
                                 # cpu or cuda
  rollout: onnxruntime           # learned cells' candidate rollouts: torch, or the model's own rollout traced
                                 # onto ONNX Runtime's CPU provider (1.70x faster on 40 cells, 1.52x over a
                                 # run's learned cells, on 2 cores; PROTOCOL 21)
  group_flows: true              # learned cells: one job per (method, boat, task) plans its ten families'
                                 # cells together (true; 1.6x faster, the same bytes) or one job per cell
                                 # (false; PROTOCOL 21)
  los:                           # the LOS controllers' details the paper does not state, the same for every
                                 # LOS controller of a boat (flowmo.plan.los.LOSSettings; PROTOCOL 15)
    cruise: {twin: 0.8, triangle: 0.8}       # surge command held far from the goal
    slow_radius: {twin: 8.0, triangle: 1.5}  # [m] within it the surge command falls with the goal distance
    cross_track_sway: 2.0        # triangle: sideways force per m of cross-track error, every controller
    cross_track_damping: 2.0     # triangle: ... per m/s of cross-track velocity
    turn_limit: {twin: 1.0, triangle: 1.0}   # the largest yaw command of the heading law
  ceiling:                       # the planner's ceiling: plan.planner over the true simulator, a diagnostic
    episodes: null               # of the grid on its own paired episodes; per cell, the first N (null: all)
  ladder:                        # the planner's ladder: the ceiling degraded one way at a time, a diagnostic
    episodes: 1                  # of the grid on its own paired episodes; per cell, the first N (PROTOCOL 25)
    pose: [0.16, 0.06]           # common error of the current pose: sigma [m per axis, rad]
    velocity: [0.08, 0.05]       # with it, of the velocity: sigma [m/s per axis, rad/s]
    candidate: [[0.025, 0.015], [0.05, 0.03], [0.1, 0.06]]  # each candidate's own velocity error, 3 sizes
    response_every: 40           # steps between differential-response measurements of an episode
  planner:                       # the one sampling planner of the four learned methods
    candidates: 32               # paper: 512 (PROTOCOL 16: the ceiling and cost of each budget tried)
    horizon: 45                  # the paper's: the twin must turn before it can move where it is going
    iterations: 3                # paper: 4
    elites: 8                    # paper: 64
    init_std: 0.6
    min_std: 0.05
    effort_weight: 0.01          # weight of sum ||a||^2 against the route's distance still to go [m]
    noise_beta: 2.0              # sampling noise with power spectrum 1/f^beta along the horizon (iCEM; 0: white)
    carry_elites: 4              # a round's best sequences kept as candidates of the next (iCEM)
    replan_every: 5              # executed steps per decision; paper: 1 (PROTOCOL 16: 5 by its rule, 10 before)
  overrides: {}                  # per learned method, planner settings for it alone (e.g. {flowmo: {candidates: 128}})
