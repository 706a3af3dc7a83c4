# The data candidate "mode_shares" of PROTOCOL 25's rule, merged over config/config.yaml for every model alike.
# The modes' shares alone: the random-action mode's share rises from 0.2 to 0.4 and the other four modes' shares
# are scaled by 0.75, the shares of "planner_commands" with the default's held (piecewise) commands, so the two
# candidates together part the shares' effect from the commands' law. Fewer of the closed-loop pilot's
# predictable commands (ridge R^2 of the next 20 commands from the past 32 on the twin: 0.54 -> 0.44 pooled;
# studies/twin_routes/command_predictability.py).
data:
  modes:
    random_action: 0.4
    push_and_coast: 0.15
    passive_drift: 0.1125
    goal_seeking: 0.1875
    waypoint_following: 0.15
