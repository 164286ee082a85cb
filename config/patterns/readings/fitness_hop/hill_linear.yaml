# Activation pattern for M[hill,linear]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: hill
fv: linear
grid_step: 0.025
activation: [0.25, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25, 0.0, 0.0, 0.75, 1.0, 1.0, 1.0,
  1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0, 1.0]
release_height: 1.1513827948033923
provenance:
  reading: fitness_hop
  fitness_height: hop
  method: genetic algorithm (Haeufle et al. 2010, appendix A)
  seed: 1
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [0.121132, 0.121365, 0.121132]
  population: 200
  generations: 100
  fitness: 0.121365258
  y0: 1.151382795
  y1: 1.161775655
  T: 0.62489641
  unconstrained_genes: held at the nearest gene used in stance
