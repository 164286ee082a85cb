# Activation pattern for M[constant,constant]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: constant
fv: constant
grid_step: 0.025
activation: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0]
release_height: 1.1444999999999097
provenance:
  method: 'full activation A = 1 at T = 0.5 s: fitter than every GA run (see fitness_of_each_run)'
  seed: null
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [1.144276, 1.144276, 1.144276]
  population: 200
  generations: 100
  full_activation_fitness: 1.1445
  fitness: 1.1445
  y0: 1.1445
  y1: 1.1445
  T: 0.5
  unconstrained_genes: held at the nearest gene used in stance
