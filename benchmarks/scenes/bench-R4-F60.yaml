# Base packing of the network benchmark: glass beads and rubber, R_D ~ 4, F = 0.6, 3000 particles.
name: bench-R4-F60
engine: liggghts
seed: 1
particles: 3000
boundary: periodic
materials:
  glass: {preset: glass-bead}
  rubber: {preset: rubber}
components:
  - {material: glass, volume_fraction: 0.6, diameter: {uniform: [2.12e-4, 3.0e-4]}}
  - {material: rubber, volume_fraction: 0.4, diameter: {uniform: [8.5e-4, 1.13e-3]}}
compression: {pressure: 1.0e4, tolerance: 0.02}
