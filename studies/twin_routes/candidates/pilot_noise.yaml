# The data candidate "pilot_noise" of PROTOCOL 25's rule, merged over config/config.yaml for every model alike.
# The closed-loop pilot's Ornstein-Uhlenbeck command noise at a per-episode scale uniform in [0.3, 0.6] in place of
# the default's [0.05, 0.3]: the upper end the planner's init_std (0.6), so goal seeking and waypoint following
# show command differences of the planner's size about a purposeful route. The modes, their shares and the
# random-action law are the default's. Screened before any model was trained (ridge R^2 of the next 20 commands
# from the past 32, studies/twin_routes/command_predictability.py): twin 0.54 -> 0.41 pooled (goal seeking 0.72 ->
# 0.50, waypoint following 0.71 -> 0.48), triangle 0.26 -> 0.19; of [0.15, 0.6], [0.3, 0.6] and [0.3, 0.9] the one
# whose noise stays within the planner's spread.
data:
  pilot:
    noise: [0.3, 0.6]
