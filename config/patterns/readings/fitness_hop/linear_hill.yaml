# Activation pattern for M[linear,hill]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: linear
fv: hill
grid_step: 0.025
activation: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
  1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0]
release_height: 1.1638256501512383
provenance:
  reading: fitness_hop
  fitness_height: hop
  method: genetic algorithm (Haeufle et al. 2010, appendix A)
  seed: 0
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [0.096137, 0.096137, 0.096137]
  population: 200
  generations: 100
  fitness: 0.09613657
  y0: 1.16382565
  y1: 1.16382565
  T: 0.706588774
  unconstrained_genes: held at the nearest gene used in stance
