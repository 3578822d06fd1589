axes:
  seed:
  - 0
command: evaluate
experiment: ../../experiment-first-gait-fresh-focused-steps_-0.01_0.01.yaml
name: evaluate
policy: ../train-fal/runs/0003_seed=3.h5
