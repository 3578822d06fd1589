axes:
  fal.fixed_floor_seed:
  - 1000000004
  - 1000000006
  - 1000000009
  seed:
  - 0
  - 1
  - 2
  - 3
  - 4
command: train-fal
experiment: ../../../experiment-first-fixed-focused.yaml
gait: ../../../learn-gait/runs/0000_seed=0.h5
name: train-fal
