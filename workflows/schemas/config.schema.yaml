$schema: "https://json-schema.org/draft/2020-12/schema"
title: pyetc sweep configuration
description: >
  A parameter sweep: size-ratio cases x conductive fractions x replicate seeds
  (x engines), or an explicit table of rows; network and analytic settings.
  SI units throughout.
type: object
additionalProperties: false
required: [materials, conductive, insulating, cases]
properties:
  out: {type: string, default: results/demo, description: output directory}
  title: {type: string, default: pyetc sweep}
  pyetc_command: {type: string, description: "command that runs pyetc in rules (default: the Python running Snakemake, -m pyetc.cli)"}
  engines:
    type: array
    items: {enum: [liggghts, yade]}
    minItems: 1
    # a repeated engine, seed or fraction collapsed into one sample without a word
    uniqueItems: true
    default: [liggghts]
  particles: {type: integer, minimum: 2, default: 3000}
  seeds:
    type: array
    items: {type: integer, minimum: 0}
    minItems: 1
    uniqueItems: true
    default: [1]
  boundary: {enum: [periodic, walls], default: periodic}
  mpi_ranks: {type: integer, minimum: 1, default: 1, description: LIGGGHTS MPI ranks per DEM job}
  materials:
    type: object
    minProperties: 1
    additionalProperties: {type: object}
  conductive:
    type: object
    additionalProperties: false
    required: [material, diameter]
    properties:
      material: {type: string}
      diameter: {type: object}
  insulating:
    type: object
    additionalProperties: false
    required: [material]
    properties:
      material: {type: string}
  cases:
    type: object
    minProperties: 1
    description: size-ratio cases; each gives the insulating component's diameter distribution
    # a case name is part of the sample id, {engine}_{case}_F..._N..._s...
    propertyNames: {pattern: "^[A-Za-z0-9.+-]+$"}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [diameter]
      properties:
        diameter: {type: object}
        label: {type: string, description: "name of the case in the report figures' legends and panel titles (the case key without one)"}
        engine_options: {type: object}
        compression: {type: object}
  fractions:
    type: array
    items: {type: number, minimum: 0, maximum: 1}
    minItems: 1
    uniqueItems: true
    default: [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
  rows:
    type: array
    description: explicit parameter rows instead of the cross product
    # an empty list ran the whole cross product without a word
    minItems: 1
    items:
      type: object
      additionalProperties: false
      required: [case, fraction]
      properties:
        case: {type: string}
        fraction: {type: number, minimum: 0, maximum: 1}
        seed: {type: integer, minimum: 0}
        particles: {type: integer, minimum: 2}
        engine: {enum: [liggghts, yade]}
  rows_file: {type: string, description: "CSV/TSV with columns case, fraction and optionally seed, particles, engine"}
  compression:
    type: object
    default: {}
  engine_options:
    type: object
    default: {}
  network:
    type: object
    additionalProperties: false
    default: {}
    properties:
      law: {enum: [bob, yun-evans, liggghts, electrical], default: yun-evans}
      radius: {enum: [hertz, lens, engine], default: hertz}
      params:
        type: object
        default: {epsilon: 0.5}
        propertyNames: {pattern: "^(epsilon|chi|chi[.].+)$"}
        additionalProperties: {type: number}
      # no default here: a value given for a law without a fluid path is refused
      # (check_config), the yun-evans default is air, 0.026 W/(m K)
      fluid_conductivity: {type: number, minimum: 0, description: "W/(m K); yun-evans only (default air, 0.026)"}
      boundary: {enum: [walls, periodic], default: walls}
      axis: {enum: [x, y, z], default: z}
      # pyetc etc --band (walls): centres within this many own radii of a face are held
      band: {type: number, exclusiveMinimum: 0, default: 1.0, description: "walls boundary band, own radii (docs/network.md M0)"}
      solver: {enum: [auto, direct, amg, jacobi, gauss-seidel], default: auto}
      # at least solvers.RTOL_MIN: double precision resolves no smaller residual
      rtol: {type: number, minimum: 1.0e-15, exclusiveMaximum: 1, default: 1.0e-10}
      variants:
        type: object
        default: {}
        description: extra network runs on every packing, e.g. adiabatic insulator
        # a variant name is part of file names and table columns (etc_<v>.json, k_eff_<v>);
        # "err" would make k_eff_err, the fit's standard-error column
        propertyNames: {pattern: "^[A-Za-z0-9-]+$", not: {const: err}}
        additionalProperties:
          type: object
          additionalProperties: false
          properties:
            law: {enum: [bob, yun-evans, liggghts, electrical]}
            boundary: {enum: [walls, periodic]}
            conductivity: {type: object, additionalProperties: {type: number, minimum: 0}}
            params:
              type: object
              propertyNames: {pattern: "^(epsilon|chi|chi[.].+)$"}
              additionalProperties: {type: number}
            fluid_conductivity: {type: number, minimum: 0}
  analytic:
    type: object
    additionalProperties: false
    default: {}
    properties:
      radius: {enum: [hertz, lens], default: hertz}
  fit:
    type: object
    additionalProperties: false
    default: {}
    properties:
      model: {enum: [parallel-column, hamilton-crosser, zehner-schlunder], default: parallel-column}
      free:
        type: array
        items: {type: string}
        minItems: 1
        uniqueItems: true
        default: [c]
      target: {type: string, default: k_eff}
  convergence:
    type: object
    additionalProperties: false
    description: speed-against-error study on one case and fraction
    properties:
      case: {type: string}
      fraction: {type: number, minimum: 0, maximum: 1}
      engine: {enum: [liggghts, yade]}
      particles:
        type: array
        items: {type: integer, minimum: 2}
        minItems: 1
        uniqueItems: true
      seeds:
        type: array
        items: {type: integer, minimum: 0}
        # an empty list (or no particles) made a study of no samples, silently
        minItems: 1
        uniqueItems: true
      solvers:
        type: array
        items: {enum: [auto, direct, amg, amg-sa, jacobi, gauss-seidel]}
        minItems: 1
        # a repeated solver or tolerance timed the same solve twice
        uniqueItems: true
        default: [direct, amg, jacobi, gauss-seidel]
      rtols:
        type: array
        items: {type: number, minimum: 1.0e-15, exclusiveMaximum: 1}
        minItems: 1
        uniqueItems: true
        default: [1.0e-4, 1.0e-6, 1.0e-8, 1.0e-10]
    required: [case, fraction, particles]
