# Default parameters of the analysis node (hop_ros.nodes.analysis).
# Load with: analysis --ros-args --params-file config/analysis.yaml
/**:
  ros__parameters:
    output: ''             # bag directory for hopper/apex + hopper/apex_event ('' = no recording)
    compression: zstd      # none | zstd | lz4
    min_pairs: 4           # perturbed pairs (starting at a release) in the window before publishing
    fit_halfwidth: 0.01    # [m] fit only pairs with |y_n - yfix| <= this (0 = all pairs)
