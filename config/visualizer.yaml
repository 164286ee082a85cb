# Default parameters of the visualizer node (hop_ros.nodes.visualizer).
# Load with: visualizer --ros-args --params-file config/visualizer.yaml
/**:
  ros__parameters:
    rate: 30.0                # [Hz] of wall time, at most 60: markers and /joint_states
    joint_states: true        # also publish /joint_states (false if another node does)
    params_file: ''           # model parameters (L0, Fmax), the simulator's; '' = config/params.yaml
    L0: 0.0                   # [m] leg rest length; 0.0 = L0 of params_file
    max_force: 0.0            # [N] muscle force drawn in the full colour; 0.0 = Fmax of params_file
