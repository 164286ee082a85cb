# Default parameters of the actuator node (hop_ros.nodes.actuator).
# Load with: actuator --ros-args --params-file config/actuator.yaml
# Table 1 values repeat config/params.yaml (Haeufle, Grimmer & Seyfarth 2010).
/**:
  ros__parameters:
    fl_model: hill            # force-length law: constant | linear | hill
    fv_model: hill            # force-velocity law: constant | linear | hill
    fl_hill_width: touchdown_0.8   # touchdown_0.8 | literal | w_absolute (MODEL.md)
    L0: 1.0                   # [m] leg rest length
    Fmax: 2500.0              # [N] maximum isometric force
    Lopt: 0.9                 # [m] optimal muscle length
    w: 0.45                   # width of the Hill force-length relation
    c: -29.96                 # curvature of the Hill force-length relation
    vmax: -3.5                # [m/s] maximum contraction velocity
    K: 1.5                    # Hill force-velocity curvature constant
    N: 1.5                    # eccentric force enhancement
    k: 10.0                   # [1/m] linear force-length slope
    mu: 0.25                  # [s/m] linear force-velocity slope
    activation_sync: true     # pair each state with the activation stamped for its step
    activation_timeout: 2.0   # [s] longest wait for that activation, then the latest value
    initial_activation: 0.0   # activation before the first valid message (0.0 ... 1.0)
