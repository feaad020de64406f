"""``pyetc predict``: analytic ETC predictions for a packing, next to their inputs.

Models (``--model``): ``parallel-column`` (closed form, eq. 7/14 of
docs/parallel-column.md, with the packing's measured phi, Z_ab, radii and
strain), ``contact-list`` (affine estimate on the actual contacts, eq. 5),
``series-parallel`` (eq. 18 on the contacts and eq. 19 closed form),
``stress-hertz`` (eq. 17, needs the packing stress and elastic constants),
``classic`` (docs/mixture-models.md), or ``all`` (default).
"""

from __future__ import annotations

import math
import os

import numpy as np

from .. import __version__
from ..analytic import inputs as inp
from ..analytic import mixture_models as mm
from ..analytic import parallel_column as pc
from ..errors import ConfigError, ModelError, PackingError, with_source
from .. import atomic
from ..atomic import refuse_replacing
from ..packing import read_packing
from .etc import packing_provenance
from ._options import NON_NEGATIVE, number, parse_assignments

NAME = "predict"
HELP = "analytic ETC predictions (parallel-column, contact-list, bounds, classic models)"

MODEL_CHOICES = ("parallel-column", "contact-list", "series-parallel", "stress-hertz",
                 "classic", "all")


def add_arguments(p):
    p.add_argument("packing", help="packing HDF5 file")
    p.add_argument("--model", action="append", choices=MODEL_CHOICES, default=None,
                   help="model(s) to evaluate (repeatable; default all)")
    p.add_argument("--conductivity", action="append", default=[], metavar="MATERIAL=K",
                   help="override a material conductivity in W/(m K), (repeatable: --conductivity glass=1.124 --conductivity rubber=0)")
    p.add_argument("--radius", choices=("hertz", "lens"), default="hertz",
                   help="contact radius: hertz a=sqrt(R* delta) (c=1) or geometric lens (c=2)")
    p.add_argument("--strain", type=float, default=None,
                   help="isotropic compressive strain (default: estimated from the overlaps)")
    p.add_argument("--strain-method", choices=("mean", "sqrt-mean"), default="mean",
                   help="overlap-based strain estimate (docs/parallel-column.md eq. 22)")
    p.add_argument("--pressure", type=NON_NEGATIVE, default=None,
                   help="mean stress in Pa for stress-hertz (default: from the packing's stress)")
    p.add_argument("--fluid-conductivity", type=NON_NEGATIVE, default=0.0,
                   help="pore-fluid conductivity for the classic models, W/(m K) (default 0: solid only)")
    p.add_argument("--sphericity", type=number(0.0, high=1.0), default=1.0,
                   help="Hamilton-Crosser sphericity, in (0, 1]")
    p.add_argument("-o", "--output", help="write the predictions as JSON (atomically)")


def _elastic(packing):
    E = packing.material_property("young")
    G = packing.material_property("shear_modulus")
    nu = packing.material_property("poisson")
    E = np.where(np.isfinite(E), E, 2 * G * (1 + nu))
    return E, nu


def predict(packing, *, models=("all",), conductivities=None, radius="hertz", strain=None,
            strain_method="mean", pressure=None, fluid_conductivity=0.0, sphericity=1.0):
    """All requested predictions for one packing as a JSON-friendly dict.

    Returns
    -------
    dict with ``inputs`` (measured on the packing) and ``predictions``
    (name -> {"value" or "tensor"/"diagonal", "equation", ...}).
    """
    models = set(models or ("all",))
    want = (lambda m: "all" in models or m in models)  # noqa: E731
    if fluid_conductivity < 0:
        raise ConfigError("must be >= 0", field="fluid-conductivity", value=fluid_conductivity)
    k = pc.material_conductivities(packing, conductivities)
    meas = inp.measure(packing, strain_method=strain_method)
    meas["conductivities"] = dict(zip(packing.material_names, k.tolist()))
    meas["radius_model"] = radius
    if strain is not None:
        if not (math.isfinite(strain) and strain >= 0):
            raise ModelError(f"strain must be finite and >= 0 (got {strain!r})")
        meas["strain"] = strain
        meas["strain_method"] = "given"
    x = np.asarray(meas["number_fractions"])
    present = x > 0
    dists = inp.size_distributions(packing)
    Zab = np.asarray(meas["coordination_matrix"])
    phi = meas["solid_fraction"]
    pred = {}
    has_contacts = meas["n_contacts"] > 0
    if want("parallel-column"):
        if has_contacts or strain is not None:
            T = pc.etc_tensor(meas["strain"], phi, Zab, conductivity=k, radius=dists,
                              fractions=x, contact=radius) if meas["coordination"] > 0 \
                else np.zeros((3, 3))
            pred["parallel_column"] = {"tensor": T.tolist(), "diagonal": np.diag(T).tolist(),
                                       "mean": float(np.trace(T) / 3), "equation": "7, 14"}
            if meas.get("strain_tensor") is not None and strain is None:
                try:
                    T2 = pc.etc_tensor(meas["strain_tensor"], phi, Zab, conductivity=k,
                                       radius=dists, fractions=x, contact=radius)
                    pred["parallel_column_strain_tensor"] = {
                        "tensor": T2.tolist(), "diagonal": np.diag(T2).tolist(),
                        "mean": float(np.trace(T2) / 3), "equation": "7, 11, 23"}
                except ModelError as exc:
                    pred["parallel_column_strain_tensor"] = {"error": str(exc)}
        else:
            pred["parallel_column"] = {"error": "no contacts and no --strain: no strain estimate"}
    if want("contact-list") or want("series-parallel"):
        cl = pc.contact_list_etc(packing, conductivities=k, radius=radius)
        if want("contact-list"):
            T = cl["tensor"]
            pred["contact_list"] = {"tensor": T.tolist(), "diagonal": np.diag(T).tolist(),
                                    "mean": float(np.trace(T) / 3), "equation": "5, 20",
                                    "n_contacts": cl["n_contacts"]}
        if want("series-parallel"):
            pred["series_parallel_contact_list"] = {"diagonal": cl["lower"].tolist(),
                                                    "equation": "18"}
            if has_contacts and meas["coordination"] > 0:
                lo = pc.series_parallel_closed_form(meas["strain"], phi, Zab, conductivity=k,
                                                    radius=dists, fractions=x, contact=radius)
                pred["series_parallel_closed_form"] = {"diagonal": lo.tolist(), "equation": "19"}
    if want("stress-hertz"):
        p = pressure
        if p is None and np.all(np.isfinite(packing.stress)):
            p = float(np.trace(packing.stress) / 3)
        E, nu = _elastic(packing)
        if p is None:
            pred["stress_hertz"] = {"error": "no pressure: the packing has no stress; give --pressure"}
        elif pressure is None and p < 0:
            # a packing under tension (not the one other predictions need to refuse)
            pred["stress_hertz"] = {"error": f"the packing's mean stress is tensile ({p:.4g} Pa); "
                                             "Hertz contacts need compression; give --pressure"}
        elif not np.all(np.isfinite(E[present]) & np.isfinite(nu[present])):
            pred["stress_hertz"] = {"error": "materials lack young/shear_modulus/poisson"}
        elif meas["coordination"] <= 0:
            pred["stress_hertz"] = {"error": "no contacts (Z = 0)"}
        else:
            E = np.where(present, E, 1.0)
            nu = np.where(present, nu, 0.0)
            try:
                T = pc.etc_stress_hertz(p, phi, Zab, conductivity=k, radius=dists,
                                        fractions=x, young=E, poisson=nu)
                pred["stress_hertz"] = {"value": float(T[0, 0]), "pressure": p,
                                        "equation": "17"}
            except ModelError as exc:
                # materials outside the Hertz model's range (a Poisson ratio above 0.5)
                # cost this prediction only
                pred["stress_hertz"] = {"error": str(exc)}
    if want("classic"):
        vs = np.asarray(meas["volume_fractions"]) * phi
        kk = np.append(k, fluid_conductivity)
        vv = np.append(vs, 1 - phi)
        vv = vv / vv.sum()
        cm = mm.classic_models(kk, vv, fluid_index=len(k), sphericity=sphericity)
        cm["fluid_conductivity"] = fluid_conductivity
        pred["classic"] = cm
    return {"pyetc_version": __version__, "inputs": meas, "predictions": pred}


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.5g}"
    if isinstance(v, list) and v and isinstance(v[0], float):
        return "[" + ", ".join(f"{a:.5g}" for a in v) + "]"
    return str(v)


def _print(result, source):
    meas = result["inputs"]
    print(f"# {source}")
    print("inputs:")
    for key in ("materials", "n_particles", "n_contacts", "solid_fraction", "coordination",
                "number_fractions", "volume_fractions", "conductivities", "strain",
                "strain_method", "radius_model"):
        if key in meas:
            print(f"  {key:18s} {_fmt(meas[key])}")
    if "fabric_anisotropy" in meas:
        fa = meas["fabric_anisotropy"]
        print(f"  {'fabric |dev F|':18s} {fa['deviator_norm']:.4g} "
              f"(isotropic sampling, rms {fa['isotropic_expectation']:.4g})")
    print("predictions (W/(m K); diagonal xx, yy, zz):")
    for name, p in result["predictions"].items():
        if name == "classic":
            for cname, val in p.items():
                print(f"  classic.{cname:34s} {_fmt(val)}")
            continue
        if "error" in p:
            print(f"  {name:42s} n/a: {p['error']}")
        elif "diagonal" in p:
            print(f"  {name:42s} {_fmt(p['diagonal'])}   (eq. {p['equation']})")
        else:
            print(f"  {name:42s} {_fmt(p['value'])}   (eq. {p['equation']})")


def write_json(path, obj):
    """Write ``obj`` as JSON atomically (keys sorted)."""
    atomic.write_json(path, obj, sort_keys=True)


def run(args):
    if args.output:
        refuse_replacing(args.output, {args.packing: "the input packing"})
    packing = read_packing(args.packing)
    cond = parse_assignments(args.conductivity, "conductivity")
    try:
        result = predict(packing, models=args.model or ("all",), conductivities=cond or None,
                         radius=args.radius, strain=args.strain, strain_method=args.strain_method,
                         pressure=args.pressure, fluid_conductivity=args.fluid_conductivity,
                         sphericity=args.sphericity)
    except (ModelError, ConfigError, PackingError) as exc:
        # name the packing, as etc and validate do (the models do not know it)
        raise with_source(exc, args.packing) from None
    result["packing"] = os.path.abspath(args.packing)
    # the options that shaped the predictions, and where the packing came from
    result["settings"] = {"models": list(args.model or ("all",)), "radius": args.radius,
                          "strain": args.strain, "strain_method": args.strain_method,
                          "pressure": args.pressure, "fluid_conductivity": args.fluid_conductivity,
                          "sphericity": args.sphericity, "conductivity": cond}
    result["provenance"] = packing_provenance(packing)
    # of every conductivity and tensor in the result; strains and fractions are 1
    result["units"] = {"conductivity": "W/(m K)", "pressure": "Pa", "strain": "1"}
    _print(result, args.packing)
    if args.output:
        write_json(args.output, result)
    return 0
