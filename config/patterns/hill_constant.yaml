# Activation pattern for M[hill,constant]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: hill
fv: constant
grid_step: 0.025
activation: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0]
release_height: 1.1379575819410241
provenance:
  method: 'full activation A = 1 at T = 0.5 s: fitter than every GA run (see fitness_of_each_run)'
  seed: null
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [1.137415, 1.137415, 1.137415]
  population: 200
  generations: 100
  full_activation_fitness: 1.137957582
  fitness: 1.137957582
  y0: 1.137957582
  y1: 1.137957582
  T: 0.5
  unconstrained_genes: held at the nearest gene used in stance
