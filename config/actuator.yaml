# Default parameters of the actuator node (hop_ros.nodes.actuator).
# Load with: actuator --ros-args --params-file config/actuator.yaml
# Model values (Fmax, vmax, ...) come from params_file; set one with e.g. -p Fmax:=3000.0.
/**:
  ros__parameters:
    fl_model: hill            # force-length law: constant | linear | hill
    fv_model: hill            # force-velocity law: constant | linear | hill
    activation_source: auto   # stamped | auto (stamped while published) | latest
    activation_timeout: 2.0   # [s] longest wait for that activation (0 = never wait: realtime)
    initial_activation: 0.0   # activation before the first valid message (0.0 ... 1.0)
    state_topic: hopper/state # or /joint_states (ros2_control's joint_state_broadcaster)
    joint_name: hopper        # the joint of the state messages that drives the muscle
    command_form: joint_state # joint_state (muscle/force) | float64_multi_array (ros2_control)
    command_topic: ''         # '' = muscle/force, or effort_controller/commands
    params_file: ''           # model parameters; '' = the package's config/params.yaml
