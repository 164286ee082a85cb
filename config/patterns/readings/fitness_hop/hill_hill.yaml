# Activation pattern for M[hill,hill]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: hill
fv: hill
grid_step: 0.025
activation: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0]
release_height: 1.0787210656112407
provenance:
  reading: fitness_hop
  fitness_height: hop
  method: genetic algorithm (Haeufle et al. 2010, appendix A)
  seed: 1
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [0.071865, 0.07187, 0.07187]
  population: 200
  generations: 100
  fitness: 0.071870105
  y0: 1.078721066
  y1: 1.078721066
  T: 0.543514152
  unconstrained_genes: held at the nearest gene used in stance
