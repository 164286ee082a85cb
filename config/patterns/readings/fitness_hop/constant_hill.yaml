# Activation pattern for M[constant,hill]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: constant
fv: hill
grid_step: 0.025
activation: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0]
release_height: 1.0834893602630853
provenance:
  reading: fitness_hop
  fitness_height: hop
  method: genetic algorithm (Haeufle et al. 2010, appendix A)
  seed: 0
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [0.076684, 0.076684, 0.076684]
  population: 200
  generations: 100
  fitness: 0.076683991
  y0: 1.08348936
  y1: 1.08348936
  T: 0.540755905
  unconstrained_genes: held at the nearest gene used in stance
