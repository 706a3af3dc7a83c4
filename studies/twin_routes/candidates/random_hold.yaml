# The data candidate "random_hold" of PROTOCOL 25's rule, merged over config/config.yaml for every model alike.
# The random-action mode's hold time alone: each held command lasts 1 to 4 steps on average (the hold drawn per
# episode), in place of the default's 4 to 20, the shortest of the holds screened. The modes' shares, the
# pilot and the recipe are the default's. The random-action commands become unpredictable from their past (ridge
# R^2 of the next 20 commands from the past 32: 0.14 -> -0.04 on the twin) and the twin's pooled value falls
# 0.54 -> 0.47 (studies/twin_routes/command_predictability.py).
data:
  random_action:
    hold: [1, 4]
