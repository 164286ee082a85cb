# Activation pattern for M[constant,hill]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: constant
fv: hill
grid_step: 0.025
activation: [0.5, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0, 1.0, 0.0, 1.0, 0.5, 0.5, 0.25, 0.75, 0.0, 0.5, 0.5, 0.0, 0.0, 0.5, 1.0,
  0.75, 0.25]
release_height: 1.0760957333257777
provenance:
  reading: keep
  fitness_height: apex
  method: genetic algorithm (Haeufle et al. 2010, appendix A)
  seed: 0
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [1.076096, 1.076096, 1.076096]
  population: 200
  generations: 100
  fitness: 1.076095733
  y0: 1.076095733
  y1: 1.076095733
  T: 0.499111686
  unconstrained_genes: kept as the GA left them
