# Lee, Yun & Choi (2015) Case 2 (R_D ~ 4) at F_GB = 40 %: glass beads 0.212-0.3 mm, rubber 0.85-1.13 mm.
name: glass-rubber-R4-F40
engine: liggghts
seed: 1
particles: 3000
boundary: periodic
materials:
  glass: {preset: glass-bead}
  rubber: {preset: rubber, poisson: 0.49}
components:
  - {material: glass, volume_fraction: 0.4, diameter: {uniform: [2.12e-4, 3.0e-4]}}
  - {material: rubber, volume_fraction: 0.6, diameter: {uniform: [8.5e-4, 1.13e-3]}}
compression: {pressure: 1.0e4, tolerance: 0.01}
