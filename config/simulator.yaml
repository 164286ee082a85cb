# Default parameters of the simulator node (hop_ros.nodes.simulator).
# Load with: simulator --ros-args --params-file config/simulator.yaml
/**:
  ros__parameters:
    release_height: 1.05      # [m] drop height at start and on hopper/reset (1.0 ... 1.5)
    control_period: 0.001     # [s] force sampled and held per period (read-only, whole ns)
    mode: lockstep            # lockstep (deterministic) | realtime (wall-clock paced)
    step_timeout: 1.0         # [s] lockstep: no answer this long -> stall warning + re-send
    max_hops: 0               # end the run after this many apexes (0 = unlimited)
    max_sim_time: 0.0         # [s] end the run at this simulation time (0.0 = unlimited)
    min_subscribers: 1        # start once hopper/state has this many matched subscriptions
    start_after_nodes: ['']   # ... and these nodes (by name) listen to hopper/state or apex_event
    start_delay: 0.25         # [s] then wait this long (the other nodes' links match too)
    params_file: ''           # model parameters (L0, m, g, ground_clamp); '' = config/params.yaml
