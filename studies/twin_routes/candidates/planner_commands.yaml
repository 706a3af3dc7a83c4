# The data candidate "planner_commands" of PROTOCOL 25's rule, merged over config/config.yaml for every model
# alike. The random-action mode draws its commands as the planner samples its candidates: blocks of 45 steps
# (the planner's horizon), each a mean uniform in [-1, 1] plus coloured noise of spread 0.6 and exponent 2 (its
# init_std and noise_beta), the default's block, spread and beta. Its share rises from 0.2 to 0.4, the other four
# modes' shares scaled by 0.75: fewer of the closed-loop pilot's predictable commands (ridge R^2 of the next 20
# commands from the past 32 on the twin: 0.54 -> 0.45 pooled; studies/twin_routes/command_predictability.py).
data:
  modes:
    random_action: 0.4
    push_and_coast: 0.15
    passive_drift: 0.1125
    goal_seeking: 0.1875
    waypoint_following: 0.15
  random_action:
    spectrum: coloured
