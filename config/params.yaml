# Table 1 of Haeufle, Grimmer & Seyfarth 2010 (SI units), and the choices made where the paper is
# ambiguous (see README, "Model choices"). Loaded by hop_ros.model.load_params().
params:
  L0: 1.0          # leg rest length [m]
  m: 80.0          # body mass [kg]
  g: 10.0          # gravitational acceleration [m/s^2]
  Fmax: 2500.0     # maximum isometric muscle force [N]
  Lopt: 0.9        # optimal muscle length [m]
  w: 0.45          # width of the Hill force-length relation
  c: -29.96        # curvature of the Hill force-length relation
  vmax: -3.5       # maximum contraction velocity [m/s]
  K: 1.5           # curvature constant of the Hill force-velocity relation
  N: 1.5           # eccentric force enhancement
  k: 10.0          # linear force-length slope [1/m]
  mu: 0.25         # linear force-velocity slope [s/m]
  fl_hill_width: touchdown_0.8   # touchdown_0.8 | literal | w_absolute
  fitness_height: apex           # apex (H = y1) | hop (H = y1 - L0)
  ground_clamp: true             # ground force = max(Fm, 0)
