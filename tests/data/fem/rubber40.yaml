# Small DEM packing for the continuum (voxel) reference, docs/validation.md.
# One soft material so that the contacts are resolvable on a voxel grid:
# Hertz a/r ~ (1.4 p/E*)^(1/3) ~ 0.1 at 40 kPa with E* = 57 MPa (rubber,
# nu = 0.49 as in the project's other rubber scenes).  Low friction (0.1)
# gives a denser packing and a higher coordination than the preset's 0.5,
# so a 40-particle periodic cell still has a spanning contact network.
name: fem-rubber40
engine: liggghts
seed: 7
particles: 40
boundary: periodic
materials:
  rubber: {preset: rubber, poisson: 0.49, friction: 0.1}
components:
  - {material: rubber, volume_fraction: 1.0, diameter: {uniform: [1.8e-3, 2.2e-3]}}
compression: {pressure: 4.0e4, tolerance: 0.02}
# Made with the time step of the day: 0.17 x Rayleigh (steps_per_contact 10 keeps the
# contact bound out of the way), so this scene still gives the recorded run's step.
engine_options: {timeout: 900, timestep_factor: 0.17, steps_per_contact: 10}
