# Default profile: a 2-core CPU laptop, `snakemake --cores 2 all`.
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
  initial:                       # initial state, each uniform in its range
    margin: 1.5                  # initial position in [margin, 10 - margin]^2 [m]
    surge: [-0.1, 0.6]           # u [m/s]
    sway: [-0.15, 0.15]          # v [m/s]
    yaw_rate: [-0.3, 0.3]        # r [rad/s]

render:
  size: 64                       # image side [px]; paper: 160
