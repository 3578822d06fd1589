axes:
  seed:
  - 0
command: evaluate
experiment: ../../experiment-robust-gait-fresh-paper-steps_-0.01_0.01.yaml
name: evaluate
policy: ../train-fal/runs/0002_seed=2.h5
