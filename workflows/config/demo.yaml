# Demo sweep: 3 size ratios x 3 fractions, small packings, one seed; about 2 minutes on 2 cores.
title: demo (glass beads and rubber, Lee et al. 2015 cases at small N)
out: results/demo
engines: [liggghts]
particles: 1200
seeds: [1]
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
fractions: [0.2, 0.6, 1.0]
compression: {pressure: 1.0e4, tolerance: 0.02}
engine_options: {timeout: 900}
network:
  law: yun-evans
  radius: hertz
  params: {epsilon: 0.5}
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
  particles: [600, 1200]
  solvers: [direct, amg, jacobi, gauss-seidel]
  rtols: [1.0e-4, 1.0e-6, 1.0e-8, 1.0e-10]
