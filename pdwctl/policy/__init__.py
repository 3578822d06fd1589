"""The policy a learner hands on, as training, evaluation and the device all read it.

- ``target``: the target gait (θ_p^d, A_p^d and its fixed point, ``TargetGait``), and eq. 15,
  A = A_p^d + U (``apply_offsets``).
- ``fis``: the fuzzy inference system of FAL (Table II's strong triangular partitions, the
  81 product rules' truth values).
- ``kernel``: the policy's arithmetic, compiled, the only implementation in the package:
  memberships, truth values, the greedy U = Σ α p* and eq. 15 (``apply_offsets_into``).
- ``greedy``: the trained fuzzy policy, every rule's best local action weighted by its truth
  value (``greedy_fis``): the one greedy FIS in the package, on ``kernel``'s functions,
  which the learners' compiled trials (``fal_kernel``) call inside their kernels; deploy/
  turns its tables into the image's controller.

It imports nothing of the learners, so deploy/ reads and runs a policy without them.
"""
