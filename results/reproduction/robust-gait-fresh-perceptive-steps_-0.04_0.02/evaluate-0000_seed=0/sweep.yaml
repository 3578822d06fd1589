axes:
  seed:
  - 0
command: evaluate
experiment: ../../experiment-robust-gait-fresh-perceptive-steps_-0.04_0.02.yaml
name: evaluate
policy: ../train-fal/runs/0000_seed=0.h5
