"""Continuum references for steady conduction in the solid union of spheres.

:mod:`pyetc.fem.axisym`
    axisymmetric P2 finite elements (gmsh + scikit-fem) for a periodic chain of
    overlapping spheres and for a pair of different spheres (radii and
    conductivities), very fine near the contact neck;
:mod:`pyetc.fem.voxel`
    a finite-volume solve on a voxel grid of the solid indicator for 3D cells
    (simple-cubic, BCC, FCC) and small periodic random packings;
:mod:`pyetc.fem.richardson`
    observed order and Richardson extrapolation of refinement studies;
:mod:`pyetc.fem.compare`
    network and parallel-column values for the same geometries, computed by
    the user-facing code (:mod:`pyetc.laws`, :func:`pyetc.network.build_network`,
    :mod:`pyetc.etc`, :mod:`pyetc.analytic.parallel_column`), and the chi fits
    of the Yun-Evans law;
:mod:`pyetc.fem.study`
    the validation cases (chain, dissimilar pair, off-grid voxel chain, lattices,
    a periodic DEM or generated packing).

Solid-only conduction: the voxel solver keeps only solid voxels as unknowns
(pores narrower than two cells are cut out by default; see the voxel module).  Details and measured accuracy are in
``docs/validation.md``.
"""
