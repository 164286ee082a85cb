# Activation pattern for M[hill,linear]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: hill
fv: linear
grid_step: 0.025
activation: [0.0, 0.25, 0.0, 0.0, 0.5, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 0.5, 0.25, 1.0, 0.5, 0.25, 0.0, 0.75, 0.0, 0.25, 0.25, 0.5, 1.0, 0.0, 0.75,
  0.75, 0.0, 1.0]
release_height: 1.108636048653084
provenance:
  reading: keep
  fitness_height: apex
  method: genetic algorithm (Haeufle et al. 2010, appendix A)
  seed: 2
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [1.108636, 1.108636, 1.108636]
  population: 200
  generations: 100
  fitness: 1.108636048
  y0: 1.108636049
  y1: 1.108636048
  T: 0.49475431
  unconstrained_genes: kept as the GA left them
