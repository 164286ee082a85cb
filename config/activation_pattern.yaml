# Default parameters of the activation_pattern node (hop_ros.nodes.activation_pattern).
# Load with: activation_pattern --ros-args --params-file config/activation_pattern.yaml
/**:
  ros__parameters:
    pattern_file: ''          # pattern YAML; '' = config/patterns/<fl_model>_<fv_model>.yaml
    fl_model: hill            # model of the committed pattern used when pattern_file is ''
    fv_model: hill
    params_file: ''           # model parameters, the simulator's; '' = config/params.yaml
