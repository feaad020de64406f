# Electrical percolation test of Lee, Yun & Choi (2015) section 5.2: chrome balls (conductor) and
# glass beads (insulator), Case 1 (R_D ~ 1), hard-core percolation (direct contacts only),
# 112 kPa, F_CH from 20 % to 40 % in 1 % steps.  Table 5's diameters are garbled in our copy;
# we take chrome 0.84-1.0 mm and glass 0.84-1.19 mm for R_D ~ 1.
title: chrome-ball / glass-bead electrical percolation (Lee et al. 2015, section 5.2)
out: results/percolation
engines: [liggghts]
particles: 3000
seeds: [1]
boundary: periodic
mpi_ranks: 1
materials:
  chrome: {preset: chrome-ball}
  glass: {preset: glass-bead}
conductive: {material: chrome, diameter: {uniform: [8.4e-4, 1.0e-3]}}
insulating: {material: glass}
cases:
  R1: {diameter: {uniform: [8.4e-4, 1.19e-3]}, label: "Case 1, R_D ~ 1"}
fractions: [0.20, 0.21, 0.22, 0.23, 0.24, 0.25, 0.26, 0.27, 0.28, 0.29, 0.30,
            0.31, 0.32, 0.33, 0.34, 0.35, 0.36, 0.37, 0.38, 0.39, 0.40]
compression: {pressure: 1.12e5, tolerance: 0.01}
engine_options: {timeout: 3600}
network:
  law: electrical
  radius: hertz
  params: {}
  fluid_conductivity: 0.0
  boundary: walls
  axis: z
  variants: {}
analytic: {radius: hertz}
fit: {model: parallel-column, free: [c]}
