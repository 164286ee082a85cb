# Activation pattern for M[constant,linear]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: constant
fv: linear
grid_step: 0.025
activation: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.75, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0]
release_height: 1.1563696534714774
provenance:
  reading: fitness_hop
  fitness_height: hop
  method: genetic algorithm (Haeufle et al. 2010, appendix A)
  seed: 1
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [0.125805, 0.126921, 0.125805]
  population: 200
  generations: 100
  fitness: 0.12692087
  y0: 1.156369653
  y1: 1.166867924
  T: 0.619696622
  unconstrained_genes: held at the nearest gene used in stance
