# Default parameters of the simulator node (hop_ros.nodes.simulator).
# Load with: simulator --ros-args --params-file config/simulator.yaml
# Model values (L0, m, g, ...) come from params_file; set one with e.g. -p L0:=1.1.
/**:
  ros__parameters:
    release_height: 1.05      # [m] drop height at start and on hopper/reset (1.0 ... 1.5)
    control_period: 0.001     # [s] force sampled and held per period (read-only, whole ns)
    mode: lockstep            # lockstep (deterministic) | realtime (wall-clock paced)
    step_timeout: 1.0         # [s] no answer this long -> a warning + re-send of the state
    start_timeout: 0.0        # [s] no answer to the start probe this long -> error (0 = wait)
    max_wait: 0.0             # [s] realtime: a late step waits this long, then holds the force
    max_hops: 0               # end the run after this many apexes (0 = unlimited)
    max_sim_time: 0.0         # [s] end the run at this simulation time (0.0 = unlimited)
    wait_for_nodes: ['']      # step only once these nodes (by name) subscribe (state or events)
    perturb_every: 0          # drop near the fixed point every this many apexes (0 = never)
    perturb_size: 0.005       # [m] size of those drops (alternating +/-)
    command_form: joint_state # joint_state (muscle/force) | float64_multi_array (ros2_control)
    command_topic: ''         # '' = muscle/force, or effort_controller/commands
    params_file: ''           # model parameters; '' = the package's config/params.yaml
