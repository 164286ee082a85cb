# Activation pattern for M[linear,hill]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: linear
fv: hill
grid_step: 0.025
activation: [0.25, 0.25, 0.75, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0, 1.0, 0.0, 0.0, 0.25, 0.0, 0.75, 0.75, 0.75, 0.0, 0.25, 0.75, 1.0, 0.5,
  0.5, 0.5, 0.75]
release_height: 1.051263294377621
provenance:
  reading: keep
  fitness_height: apex
  method: genetic algorithm (Haeufle et al. 2010, appendix A)
  seed: 1
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [1.051263, 1.051263, 1.050262]
  population: 200
  generations: 100
  fitness: 1.051263294
  y0: 1.051263294
  y1: 1.051263294
  T: 0.498424293
  unconstrained_genes: kept as the GA left them
