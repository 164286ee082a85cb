# Default parameters of the bridge node (hop_ros.nodes.bridge).
# Load with: bridge --ros-args --params-file config/bridge.yaml
/**:
  ros__parameters:
    port: 8765                # WebSocket port the Foxglove app connects to (0 = any free port)
    host: 127.0.0.1           # listen on this machine only
    topics: ['']              # topics to serve (globs); [''] = every topic of the graph
    max_rate: 100.0           # [Hz] of wall time per volatile topic (0.0 = every message)
    backlog: 65536            # messages queued per client before the oldest is dropped
    history: 10000            # durable messages (events) kept per topic for late clients
    discovery_period: 0.25    # [s] look for new topics this often
