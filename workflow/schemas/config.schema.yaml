$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  FlowMo-WM artifact configuration. Every mapping is closed (an unknown key is
  an error) and every key is required; profiles other than config/config.yaml
  list only what they change and are merged over it.
$defs:
  range:
    description: "[low, high] of a uniform draw (low <= high is checked by flowmo.config)"
    type: array
    items: {type: number}
    minItems: 2
    maxItems: 2
  positive_range:
    type: array
    items: {type: number, exclusiveMinimum: 0}
    minItems: 2
    maxItems: 2
  centre_range:
    description: "range of a coordinate inside the [0, 10] workspace"
    type: array
    items: {type: number, minimum: 0, maximum: 10}
    minItems: 2
    maxItems: 2
  weight:
    type: number
    minimum: 0
  planner_override:
    type: object
    additionalProperties: false
    properties:
      candidates: {type: integer, minimum: 2}
      horizon: {type: integer, minimum: 1}
      iterations: {type: integer, minimum: 1}
      elites: {type: integer, minimum: 1}
      init_std: {type: number, exclusiveMinimum: 0}
      min_std: {type: number, minimum: 0}
      effort_weight: {type: number, minimum: 0}
      replan_every: {type: integer, minimum: 1}
      noise_beta: {type: number, minimum: 0}
      carry_elites: {type: integer, minimum: 0}
  boat_ranges:
    type: object
    additionalProperties: false
    required: [mass, inertia, X_u, X_uu, Y_v, Y_vv, N_r, N_rr, thrust, tau]
    properties:
      mass: {$ref: "#/$defs/positive_range", description: "mass [kg]"}
      inertia: {$ref: "#/$defs/positive_range", description: "yaw moment of inertia [kg m^2]"}
      X_u: {$ref: "#/$defs/positive_range", description: "linear surge drag"}
      X_uu: {$ref: "#/$defs/positive_range", description: "quadratic surge drag"}
      Y_v: {$ref: "#/$defs/positive_range", description: "linear sway drag"}
      Y_vv: {$ref: "#/$defs/positive_range", description: "quadratic sway drag"}
      N_r: {$ref: "#/$defs/positive_range", description: "linear yaw drag"}
      N_rr: {$ref: "#/$defs/positive_range", description: "quadratic yaw drag"}
      thrust: {$ref: "#/$defs/positive_range", description: "force of one thruster at command 1 [N]"}
      tau: {$ref: "#/$defs/positive_range", description: "actuator time constant [s]"}

type: object
additionalProperties: false
required: [seed, sim, data, render, windows, models, train, eval, ood, plan]
properties:
  seed:
    description: master seed of every generator
    type: integer
    minimum: 0
  sim:
    type: object
    additionalProperties: false
    required: [dt, substeps, boats, flows]
    properties:
      dt: {type: number, exclusiveMinimum: 0, maximum: 1, description: "control step [s]"}
      substeps: {type: integer, minimum: 1, maximum: 64, description: "RK4 steps per control step"}
      boats:
        type: object
        additionalProperties: false
        required: [twin, triangle]
        properties:
          twin: {$ref: "#/$defs/boat_ranges"}
          triangle: {$ref: "#/$defs/boat_ranges"}
      flows:
        type: object
        additionalProperties: false
        required: [speed, vortex, double_gyre, source_sink, source_sink_pair, gradient, shear, turbulent_patch,
                   random_fourier]
        properties:
          speed: {$ref: "#/$defs/positive_range", description: "characteristic flow speed U [m/s]"}
          vortex:
            type: object
            additionalProperties: false
            required: [centre, core_radius]
            properties:
              centre: {$ref: "#/$defs/centre_range"}
              core_radius: {$ref: "#/$defs/positive_range"}
          double_gyre:
            type: object
            additionalProperties: false
            required: [phase]
            properties:
              phase: {$ref: "#/$defs/range"}
          source_sink:
            type: object
            additionalProperties: false
            required: [centre, core_radius]
            properties:
              centre: {$ref: "#/$defs/centre_range"}
              core_radius: {$ref: "#/$defs/positive_range"}
          source_sink_pair:
            type: object
            additionalProperties: false
            required: [midpoint, separation, core_radius]
            properties:
              midpoint: {$ref: "#/$defs/centre_range"}
              separation: {$ref: "#/$defs/positive_range"}
              core_radius: {$ref: "#/$defs/positive_range"}
          gradient:
            type: object
            additionalProperties: false
            required: [sharpness]
            properties:
              sharpness: {$ref: "#/$defs/positive_range"}
          shear:
            type: object
            additionalProperties: false
            required: [offset, width]
            properties:
              offset: {$ref: "#/$defs/range"}
              width: {$ref: "#/$defs/positive_range"}
          turbulent_patch:
            type: object
            additionalProperties: false
            required: [eddies, centre, patch_radius, eddy_core]
            properties:
              eddies: {type: integer, minimum: 1, maximum: 64}
              centre: {$ref: "#/$defs/centre_range"}
              patch_radius: {$ref: "#/$defs/positive_range"}
              eddy_core: {$ref: "#/$defs/positive_range"}
          random_fourier:
            type: object
            additionalProperties: false
            required: [modes, wavelength]
            properties:
              modes: {type: integer, minimum: 1, maximum: 64}
              wavelength: {$ref: "#/$defs/positive_range"}
  data:
    type: object
    additionalProperties: false
    required: [train_episodes, test_episodes, steps, boats, flow_families, modes, random_action, pilot, initial]
    properties:
      train_episodes: {type: integer, minimum: 1, description: "training episodes"}
      test_episodes: {type: integer, minimum: 1, description: "held-out test episodes"}
      steps: {type: integer, minimum: 1, description: "simulator steps per episode"}
      boats:
        description: morphology proportions
        type: object
        additionalProperties: false
        required: [twin, triangle]
        properties:
          twin: {$ref: "#/$defs/weight"}
          triangle: {$ref: "#/$defs/weight"}
      flow_families:
        description: relative weights of the ten flow families
        type: object
        additionalProperties: false
        required: [none, uniform, vortex, double_gyre, source_sink, source_sink_pair, gradient, shear,
                   turbulent_patch, random_fourier]
        properties:
          none: {$ref: "#/$defs/weight"}
          uniform: {$ref: "#/$defs/weight"}
          vortex: {$ref: "#/$defs/weight"}
          double_gyre: {$ref: "#/$defs/weight"}
          source_sink: {$ref: "#/$defs/weight"}
          source_sink_pair: {$ref: "#/$defs/weight"}
          gradient: {$ref: "#/$defs/weight"}
          shear: {$ref: "#/$defs/weight"}
          turbulent_patch: {$ref: "#/$defs/weight"}
          random_fourier: {$ref: "#/$defs/weight"}
      modes:
        description: trajectory-generation mode proportions
        type: object
        additionalProperties: false
        required: [random_action, push_and_coast, passive_drift, goal_seeking, waypoint_following]
        properties:
          random_action: {$ref: "#/$defs/weight"}
          push_and_coast: {$ref: "#/$defs/weight"}
          passive_drift: {$ref: "#/$defs/weight"}
          goal_seeking: {$ref: "#/$defs/weight"}
          waypoint_following: {$ref: "#/$defs/weight"}
      random_action:
        description: the random-action mode's commands
        type: object
        additionalProperties: false
        required: [spectrum, hold, block, spread, beta]
        properties:
          spectrum:
            description: "piecewise (held commands uniform in [-1, 1]) or coloured (blocks of coloured noise)"
            enum: [piecewise, coloured]
          hold:
            description: "piecewise: steps a command is held on average, uniform per episode in [low, high]"
            type: array
            items: {type: number, minimum: 1}
            minItems: 2
            maxItems: 2
          block: {type: integer, minimum: 1, description: "coloured: steps per block"}
          spread: {type: number, minimum: 0, description: "coloured: the noise's standard deviation per step"}
          beta: {type: number, minimum: 0, description: "coloured: the noise's power spectrum exponent"}
      pilot:
        description: the closed-loop modes' pilot
        type: object
        additionalProperties: false
        required: [noise, theta]
        properties:
          noise: {$ref: "#/$defs/range"}
          theta: {type: number, exclusiveMinimum: 0, maximum: 1, description: "OU mean reversion per step"}
      initial:
        type: object
        additionalProperties: false
        required: [margin, surge, sway, yaw_rate]
        properties:
          margin: {type: number, minimum: 0, maximum: 4.9, description: "initial position in [margin, 10 - margin]^2"}
          surge: {$ref: "#/$defs/range"}
          sway: {$ref: "#/$defs/range"}
          yaw_rate: {$ref: "#/$defs/range"}
  render:
    type: object
    additionalProperties: false
    required: [size, hull_scale]
    properties:
      size: {type: integer, minimum: 16, maximum: 512, description: "image side [px]"}
      hull_scale:
        description: "the hull drawn this many times its size (only the picture), or auto: 160 / size"
        oneOf:
          - {const: auto}
          - {type: number, exclusiveMinimum: 0, maximum: 20}
  windows:
    type: object
    additionalProperties: false
    required: [horizon]
    properties:
      horizon: {type: integer, minimum: 1, description: "predicted steps H (history fixed at 32)"}
  models:
    description: >
      the shared encoder and pose head, and one architecture section per registered world model
      (flowmo.names.MODEL_REGISTRY): the paper's four are described here; the config check requires a section for
      every registered model and refuses one for a model that is not registered
    type: object
    required: [encoder_channels, head_hidden]
    additionalProperties:
      description: "another registered model's architecture section (its class reads it)"
      type: object
    properties:
      encoder_channels:
        type: array
        items: {type: integer, minimum: 1}
        minItems: 4
        maxItems: 4
      head_hidden: {type: integer, minimum: 1}
      flowmo:
        type: object
        additionalProperties: false
        required: [embed, z_dim, c_dim, long_hidden, transition_hidden, drift_hidden]
        properties:
          embed: {type: integer, minimum: 1}
          z_dim: {type: integer, minimum: 1}
          c_dim: {type: integer, minimum: 1}
          long_hidden: {type: integer, minimum: 1}
          transition_hidden: {type: integer, minimum: 1}
          drift_hidden: {type: integer, minimum: 1}
      lewm:
        type: object
        additionalProperties: false
        required: [embed, latent, predictor_hidden, predictor_layers]
        properties:
          embed: {type: integer, minimum: 1}
          latent: {type: integer, minimum: 1}
          predictor_hidden: {type: integer, minimum: 1}
          predictor_layers: {type: integer, minimum: 1}
      rssm:
        type: object
        additionalProperties: false
        required: [embed, deter, stoch, hidden, free_nats]
        properties:
          embed: {type: integer, minimum: 1}
          deter: {type: integer, minimum: 1}
          stoch: {type: integer, minimum: 1}
          hidden: {type: integer, minimum: 1}
          free_nats: {type: number, minimum: 0}
      tdmpc2:
        type: object
        additionalProperties: false
        required: [embed, latent, hidden, simnorm_group]
        properties:
          embed: {type: integer, minimum: 1}
          latent: {type: integer, minimum: 1}
          hidden: {type: integer, minimum: 1}
          simnorm_group: {type: integer, minimum: 1}
  train:
    type: object
    additionalProperties: false
    required: [steps, batch, pool, lr, warmup, decay, weight_decay, grad_clip, loss, checkpoint_every, log_every, device,
               micro_batch, precision, seeds]
    properties:
      steps: {type: integer, minimum: 1, description: "AdamW steps"}
      batch: {type: integer, minimum: 1, description: "windows per step"}
      pool: {type: integer, minimum: 1, description: "fixed pool of training windows"}
      lr: {type: number, exclusiveMinimum: 0}
      warmup: {type: integer, minimum: 0, description: "steps of linear learning-rate warm-up from lr / warmup to lr"}
      decay:
        description: "after the warm-up: constant lr (none) or a cosine from lr down to 10 % of it at the last step"
        enum: [none, cosine]
      weight_decay: {type: number, minimum: 0}
      grad_clip: {type: number, minimum: 0, description: "max gradient norm; 0 turns clipping off"}
      loss:
        type: object
        additionalProperties: false
        required: [position, heading, current, delta, kl, position_scale]
        properties:
          position: {type: number, minimum: 0}
          heading: {type: number, minimum: 0}
          current: {type: number, minimum: 0}
          delta: {type: number, minimum: 0}
          kl: {type: number, minimum: 0}
          position_scale:
            description: >
              metres per unit of position in the loss: 10 (the workspace's side, positions as x / 10) or their
              spread (2.887, the standard deviation of a uniform position on [0, 10]); paper/PROTOCOL.md section 10
            type: number
            exclusiveMinimum: 0
      checkpoint_every: {type: integer, minimum: 1}
      log_every: {type: integer, minimum: 1}
      device: {enum: [auto, cpu, cuda]}
      micro_batch:
        description: >
          windows per micro-batch of a training step, whose gradients accumulate into one optimizer step (the
          same optimization as the whole batch, up to the order of sums); 0: the whole batch at once; auto: the
          largest power-of-two share of the batch whose estimated step fits the device's available memory
          (flowmo.memory), halved again on a CUDA out-of-memory error
        oneOf:
          - {type: integer, minimum: 0}
          - {const: auto}
      precision:
        description: >
          fp32 (the paper's), tf32 (CUDA matrix products in TensorFloat-32; no effect on CPU) or bf16 (the
          forward pass under bfloat16 autocast, weights and optimizer in fp32)
        enum: [fp32, tf32, bf16]
      seeds:
        description: >
          training seeds: each model is trained once per seed, as its own cached job (seed 0 under results/, seed s
          under results/seeds/s/), and evaluated, ablated, probed and planned with each; with two or more, every
          interval of the claims check is a two-level bootstrap (seeds, then episodes within a seed). Seed 0 must
          be one of them: its run is the one the tables and figures show
        type: array
        items: {type: integer, minimum: 0}
        minItems: 1
        uniqueItems: true
      from:
        description: >
          null to train; else a reference folder (a path, relative to the checkout or absolute) whose trained
          models the training rules install in place of training: each model file checked against the sha256
          its manifest records, and against this profile's image size, windows, architecture and training
          steps. Training seed 0's models only (a reference keeps no others)
        type: [string, "null"]
        minLength: 1
  eval:
    type: object
    additionalProperties: false
    required: [windows, batch, bootstrap, probe_alphas]
    properties:
      windows: {type: integer, minimum: 4, description: "held-out evaluation windows (test episodes only)"}
      batch: {type: integer, minimum: 1, description: "windows per inference chunk"}
      bootstrap: {type: integer, minimum: 10, description: "bootstrap resamples over episodes"}
      probe_alphas:
        description: "the probes' ridge penalties, logspace(low, high, count): the grid of their cross-validation
          grouped by episode; a penalty chosen at an edge is refused unless the error is flat there (PROTOCOL 11)"
        type: array
        items: {type: number}
        minItems: 3
        maxItems: 3
  ood:
    description: "flows outside the training distribution: extra test splits, generated like the test split and
      evaluated (never trained on), each changing one thing against sim.flows or data.flow_families (PROTOCOL 23)"
    type: object
    additionalProperties: false
    required: [splits]
    properties:
      splits:
        description: "{name: split}; a name is results/data/ood/<name> and results/eval/ood/<name>"
        type: object
        propertyNames: {pattern: "^[a-z][a-z0-9_]*$", not: {enum: [train, test]}}
        additionalProperties:
          type: object
          additionalProperties: false
          required: [episodes, windows, families, flows]
          properties:
            episodes: {type: integer, minimum: 2, description: "episodes generated (boats, modes, steps as data)"}
            windows: {type: integer, minimum: 4, description: "evaluation windows drawn from them"}
            families:
              description: "the split's flow families, equally weighted"
              type: array
              items: {enum: [none, uniform, vortex, double_gyre, source_sink, source_sink_pair, gradient, shear,
                             turbulent_patch, random_fourier]}
              minItems: 1
              uniqueItems: true
            flows:
              description: "ranges merged over sim.flows: each an existing [low, high] of sim.flows, lying outside
                it (flowmo.config); empty where the split's families are what training lacks"
              type: object
  plan:
    description: the downstream planning grid (methods x boats x tasks x flow families, one job per cell)
    type: object
    additionalProperties: false
    required: [episodes, tasks, flows, group_flows, device, rollout, los, planner, overrides, ceiling, ladder]
    properties:
      episodes: {type: integer, minimum: 1, description: "episodes per cell, the same ones for every method"}
      tasks:
        description: "the grid's tasks (all four but in the test profile)"
        type: array
        items: {enum: [reach, station_keeping, square, zigzag]}
        minItems: 1
        uniqueItems: true
      flows:
        description: "the grid's flow families (all ten but in the test profile)"
        type: array
        items: {enum: [none, uniform, vortex, double_gyre, source_sink, source_sink_pair, gradient, shear,
                       turbulent_patch, random_fourier]}
        minItems: 1
        uniqueItems: true
      device: {enum: [auto, cpu, cuda], description: "learned cells' torch device (auto: cuda if available, the
        CPU with rollout onnxruntime)"}
      rollout:
        enum: [torch, onnxruntime]
        description: "learned cells' candidate rollouts: torch, or the model's own rollout traced onto ONNX Runtime's
          CPU provider (flowmo.plan.ort; PROTOCOL 21)"
      group_flows:
        type: boolean
        description: "true: one learned job per (method, boat, task) plans the cells of every family of plan.flows
          together, in lock-step, and writes each cell's files; false: one job per cell (PROTOCOL 21)"
      ceiling:
        description: "the planner's ceiling, a diagnostic of the grid (not one of the paper's methods): the shared
          planner (plan.planner) over the true simulator on the grid's own paired episodes (PROTOCOL 16)"
        type: object
        additionalProperties: false
        required: [episodes]
        properties:
          episodes:
            description: "episodes per cell: the first this many of each cell's (null: all of plan.episodes)"
            type: [integer, "null"]
            minimum: 1
      ladder:
        description: "the planner's ladder, a diagnostic beside the ceiling: the shared planner over the true
          simulator degraded one way at a time, and each learned model's differential response
          (flowmo.plan.ladder, PROTOCOL 25)"
        type: object
        additionalProperties: false
        required: [episodes, pose, velocity, candidate, response_every]
        properties:
          episodes:
            description: "episodes per cell: the first this many of each cell's (null: all of plan.episodes)"
            type: [integer, "null"]
            minimum: 1
          pose:
            description: "rung pose: sigma of the common error of the current pose, [m per axis, rad]"
            type: array
            items: {type: number, minimum: 0}
            minItems: 2
            maxItems: 2
          velocity:
            description: "rung velocity: with the pose's, sigma of the common error of the velocity, [m/s per
              axis (surge, sway), rad/s]"
            type: array
            items: {type: number, minimum: 0}
            minItems: 2
            maxItems: 2
          candidate:
            description: "rungs candidate_1..3: sigma of each candidate's own velocity error, [m/s, rad/s] each"
            type: array
            items: {type: array, items: {type: number, minimum: 0}, minItems: 2, maxItems: 2}
            minItems: 3
            maxItems: 3
          response_every:
            description: "steps between the differential-response measurements of a running episode"
            type: integer
            minimum: 1
      los:
        description: "the LOS controllers' unstated details, the same for every LOS controller of a boat
          (flowmo.plan.los.LOSSettings, PROTOCOL 15)"
        type: object
        additionalProperties: false
        required: [cruise, slow_radius, cross_track_sway, cross_track_damping, turn_limit]
        properties:
          cruise:
            description: "per boat, the surge command held far from the goal (at least the smallest surge command
              short of a goal, flowmo.plan.los.MIN_SPEED = 0.15)"
            type: object
            additionalProperties: false
            required: [twin, triangle]
            properties:
              twin: {type: number, minimum: 0.15, maximum: 1}
              triangle: {type: number, minimum: 0.15, maximum: 1}
          slow_radius:
            description: "per boat, the distance to the goal [m] within which the surge command falls with it"
            type: object
            additionalProperties: false
            required: [twin, triangle]
            properties:
              twin: {type: number, exclusiveMinimum: 0}
              triangle: {type: number, exclusiveMinimum: 0}
          cross_track_sway: {type: number, minimum: 0, description: "triangle: sway force per m of cross-track error"}
          cross_track_damping: {type: number, minimum: 0, description: "triangle: sway force per m/s of cross-track velocity"}
          turn_limit:
            description: "per boat, the largest yaw command of the heading law (twin: differential thrust;
              triangle: the yaw wrench per unit command)"
            type: object
            additionalProperties: false
            required: [twin, triangle]
            properties:
              twin: {type: number, exclusiveMinimum: 0, maximum: 1}
              triangle: {type: number, exclusiveMinimum: 0, maximum: 1}
      planner:
        description: the shared sampling planner (cross-entropy method) of the four learned methods
        type: object
        additionalProperties: false
        required: [candidates, horizon, iterations, elites, init_std, min_std, effort_weight, replan_every,
                   noise_beta, carry_elites]
        properties:
          candidates: {type: integer, minimum: 2, description: "action sequences per refinement round"}
          horizon: {type: integer, minimum: 1, description: "planned steps"}
          iterations: {type: integer, minimum: 1, description: "refinement rounds per decision"}
          elites: {type: integer, minimum: 1, description: "best sequences the sampling distribution is refitted to"}
          init_std: {type: number, exclusiveMinimum: 0, description: "initial standard deviation of every command"}
          min_std: {type: number, minimum: 0, description: "floor of the refitted standard deviation"}
          effort_weight: {type: number, minimum: 0, description: "weight of sum ||a||^2 in the route cost"}
          replan_every: {type: integer, minimum: 1, description: "executed steps per decision (1: replan every step)"}
          noise_beta:
            type: number
            minimum: 0
            description: "exponent of the sampling noise's power spectrum 1/f^beta along the horizon (0: white, plain CEM; 2: iCEM's coloured noise)"
          carry_elites: {type: integer, minimum: 0, description: "best sequences of a round kept as candidates of the next (iCEM)"}
      overrides:
        description: >
          per learned method, planner settings that replace the shared ones for that method only (empty in
          every profile: the paper uses one planner for all four models); changing one reruns only that
          method's cells
        type: object
        additionalProperties: false
        properties:
          flowmo: {$ref: "#/$defs/planner_override"}
          lewm: {$ref: "#/$defs/planner_override"}
          rssm: {$ref: "#/$defs/planner_override"}
          tdmpc2: {$ref: "#/$defs/planner_override"}
