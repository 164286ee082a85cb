# Activation pattern for M[linear,linear]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: linear
fv: linear
grid_step: 0.025
activation: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
  1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0]
release_height: 1.1919664814872388
provenance:
  reading: fitness_hop
  fitness_height: hop
  method: genetic algorithm (Haeufle et al. 2010, appendix A)
  seed: 2
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [0.173766, 0.16382, 0.182125]
  population: 200
  generations: 100
  fitness: 0.182124692
  y0: 1.191966481
  y1: 1.360090463
  T: 0.747112587
  unconstrained_genes: held at the nearest gene used in stance
