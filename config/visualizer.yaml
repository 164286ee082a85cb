# Default parameters of the visualizer node (hop_ros.nodes.visualizer).
# Load with: visualizer --ros-args --params-file config/visualizer.yaml
# Model values (L0 for the leg, Fmax for the colour scale) come from params_file.
/**:
  ros__parameters:
    rate: 30.0                # [Hz] of wall time, at most 60: markers and /joint_states
    joint_states: true        # also publish /joint_states (false if another node does)
    max_force: 0.0            # [N] muscle force drawn in the full colour; 0.0 = Fmax
    params_file: ''           # model parameters, the simulator's; '' = config/params.yaml
