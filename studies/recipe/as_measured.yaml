# The planner as the recipe study planned its validation episodes (2026-12-24): replanning every 10 executed
# steps, the candidates' rollouts in torch (the default profile has since replanned every 5, PROTOCOL 16, on
# ONNX Runtime, PROTOCOL 21). Merged over config/config.yaml by select_recipe.py's --profile, so that `plan`
# writes the every-10 files that `report` reads, and `--replan-every 5 plan` the ones `replanning` pairs them with.
plan:
  rollout: torch
  planner:
    replan_every: 10
