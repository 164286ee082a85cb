# Activation pattern for M[constant,linear]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: constant
fv: linear
grid_step: 0.025
activation: [0.75, 0.0, 1.0, 0.0, 0.25, 0.25, 0.25, 0.25, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0, 0.25, 0.25, 0.25, 0.75, 0.5, 1.0, 1.0, 0.5, 0.75, 0.0, 0.5, 1.0, 1.0,
  1.0, 0.25, 0.25, 0.0]
release_height: 1.1162780209977132
provenance:
  reading: keep
  fitness_height: apex
  method: genetic algorithm (Haeufle et al. 2010, appendix A)
  seed: 0
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [1.112963, 1.112963, 1.112963]
  population: 200
  generations: 100
  fitness: 1.11296328
  y0: 1.116278021
  y1: 1.116278021
  T: 0.501484729
  unconstrained_genes: kept as the GA left them
