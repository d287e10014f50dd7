"""What every package of sawyer-grasp uses: the input error and its checks
(:mod:`sawyer_grasp_common.errors`), and the local and Ray task backends that spread work over
processes (:mod:`sawyer_grasp_common.parallel`). Imports nothing of the project."""
