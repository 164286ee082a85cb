# Activation pattern for M[linear,linear]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: linear
fv: linear
grid_step: 0.025
activation: [0.5, 0.25, 0.75, 0.5, 1.0, 0.0, 0.25, 0.0, 0.75, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0, 0.75, 0.5, 0.0, 1.0, 0.75, 0.5, 1.0, 0.75, 0.0, 0.5, 0.5, 1.0, 0.75, 0.75,
  1.0, 0.0, 0.25]
release_height: 1.083899028784547
provenance:
  reading: keep
  fitness_height: apex
  method: genetic algorithm (Haeufle et al. 2010, appendix A)
  seed: 2
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [1.083899, 1.083936, 1.083936]
  population: 200
  generations: 100
  fitness: 1.083935678
  y0: 1.083899029
  y1: 1.084426342
  T: 0.500226232
  unconstrained_genes: kept as the GA left them
