axes:
  fal.fixed_floor_seed:
  - 1000000000
  - 1000000001
  - 1000000002
  - 1000000003
  - 1000000004
  - 1000000005
  - 1000000006
  - 1000000007
  - 1000000008
  - 1000000009
  seed:
  - 0
  - 1
  - 2
  - 3
  - 4
command: train-fal
experiment: ../../../experiment-robust-fixed-focused.yaml
gait: ../../../learn-gait/runs/0002_seed=2.h5
name: train-fal
