"""Downstream planning (paper: "Vehicles and tasks", planning paragraph of "Training and Evaluation").

So far: the four tasks and their progress tracker (``tasks``), the LOS
reference controllers (``los``) and a batched episode runner for them
(``runner``).  The learned sampling planner and the per-cell grid come next.
"""
