# The size-ratio study of Lee, Yun & Choi (2015): Table 1 diameters, F = 0 ... 1 in steps of 0.2,
# at least 3000 particles, 3 replicate seeds, the paper's network parameters
# (Yun-Evans law, epsilon 0.50, chi 0.85 glass-glass, 0.75 rubber-rubber, 0.50 glass-rubber, air).
title: Lee, Yun & Choi 2015 size-ratio study
out: results/lee2015
engines: [liggghts]
particles: 3000
seeds: [1, 2, 3]
boundary: periodic
mpi_ranks: 1
materials:
  glass: {preset: glass-bead}
  rubber: {preset: rubber}
conductive: {material: glass, diameter: {uniform: [2.12e-4, 3.0e-4]}}
insulating: {material: rubber}
cases:
  R1: {diameter: {uniform: [2.5e-4, 3.0e-4]}, label: "Case 1, R_D ~ 1"}
  R4: {diameter: {uniform: [8.5e-4, 1.13e-3]}, label: "Case 2, R_D ~ 4"}
  R0.25: {diameter: {value: 1.12e-4}, label: "Case 3, R_D ~ 0.25"}
fractions: [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
compression: {pressure: 1.0e4, tolerance: 0.01}
engine_options: {timeout: 3600}
network:
  law: yun-evans
  radius: hertz
  params: {epsilon: 0.5, chi.glass-glass: 0.85, chi.rubber-rubber: 0.75, chi.glass-rubber: 0.5}
  fluid_conductivity: 0.026
  boundary: walls
  axis: z
  variants:
    adiabatic: {conductivity: {rubber: 0.0}}
    # solid-phase conduction only (what the parallel-column expression models)
    # on the periodic cell, as the expression assumes (no wall effects); k = tr(k)/3
    solid: {law: bob, fluid_conductivity: 0.0, boundary: periodic}
analytic: {radius: hertz}
fit: {model: parallel-column, free: [c], target: k_eff_solid}
convergence:
  case: R1
  fraction: 0.6
  particles: [1000, 3000, 10000]
