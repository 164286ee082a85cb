# Activation pattern for M[hill,hill]: genes on a 25 ms grid from the apex, linearly interpolated.
fl: hill
fv: hill
grid_step: 0.025
activation: [1.0, 0.25, 0.75, 0.75, 0.25, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0, 1.0, 1.0, 1.0, 0.25, 1.0, 1.0, 0.5, 0.0, 0.0, 1.0, 1.0, 0.5, 0.0, 0.75,
  1.0, 0.5, 0.5]
release_height: 1.0712807831245446
provenance:
  reading: keep
  fitness_height: apex
  method: genetic algorithm (Haeufle et al. 2010, appendix A)
  seed: 1
  seeds_tried: [0, 1, 2]
  fitness_of_each_run: [1.071281, 1.071281, 1.071281]
  population: 200
  generations: 100
  fitness: 1.071280783
  y0: 1.071280783
  y1: 1.071280783
  T: 0.499594768
  unconstrained_genes: kept as the GA left them
