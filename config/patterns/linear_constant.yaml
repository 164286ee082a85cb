# Activation pattern for M[linear,constant]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: linear
fv: constant
grid_step: 0.025
activation: [0.25, 0.25, 0.25, 0.25, 0.25, 0.25, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 0.0, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25,
  0.25, 0.25, 0.25, 0.25, 0.25]
release_height: 1.0973827719808367
provenance:
  method: genetic algorithm (Haeufle et al. 2010, appendix A)
  seed: 2
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [1.097329, 1.097329, 1.097641]
  population: 200
  generations: 100
  full_activation_fitness: 1.097056884
  fitness: 1.097640785
  y0: 1.097382772
  y1: 1.097654316
  T: 0.500006164
  unconstrained_genes: held at the nearest gene used in stance
