# Tiny sweep for the end-to-end pipeline test: 2 cases x 2 fractions, both engines, 300 particles.
title: tiny test sweep
out: results/tiny
engines: [liggghts, yade]
particles: 300
seeds: [1]
boundary: periodic
materials:
  glass: {preset: glass-bead}
  rubber: {preset: rubber, poisson: 0.49}
conductive: {material: glass, diameter: {uniform: [2.12e-4, 3.0e-4]}}
insulating: {material: rubber}
cases:
  R1: {diameter: {uniform: [2.5e-4, 3.0e-4]}}
  R0.5: {diameter: {value: 1.3e-4}}
fractions: [0.5, 1.0]
compression: {pressure: 1.0e4, tolerance: 0.02}
engine_options: {timeout: 600}
network:
  law: yun-evans
  variants:
    adiabatic: {conductivity: {rubber: 0.0}}
    # solid-phase conduction only (what the parallel-column expression models)
    # on the periodic cell, as the expression assumes (no wall effects); k = tr(k)/3
    solid: {law: bob, fluid_conductivity: 0.0, boundary: periodic}
fit: {model: parallel-column, free: [c], target: k_eff_solid}
convergence:
  case: R1
  fraction: 0.5
  engine: liggghts
  particles: [300]
  solvers: [direct, amg, gauss-seidel]
  rtols: [1.0e-6, 1.0e-10]
