axes:
  seed:
  - 0
command: evaluate
experiment: ../../experiment-robust-gait-fresh-focused-steps_-0.01_0.01.yaml
name: evaluate
policy: ../train-fal/runs/0004_seed=4.h5
