"""Scene descriptions: load, validate, and derive particle lists.

A scene (YAML) names the materials, the components (material, share of the
solid volume, diameter distribution), the boundary and the compression.  It is
validated against ``pyetc/schemas/scene.schema.json`` and then against the
physical rules the schema cannot express (fractions summing to 1, positive
sizes, Poisson ratios the engine accepts, a box large enough for the largest
particle).  Every error names the file and the field.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from importlib import resources

import numpy as np
import yaml

from .errors import SceneError
from .materials import resolve_material
from .textfiles import read_yaml

#: Highest Poisson ratio each engine accepts for Hertz-Mindlin contacts.
#: LIGGGHTS 3.8.0 checks 0 <= nu <= 0.5.  YADE 2023.02a's Mindlin law stays finite at
#: 0.5 (a glass/rubber run with rubber at 0.5 matched Hertz forces to machine precision,
#: docs/engines-yade.md); pyetc sets the time step itself, so YADE's own estimate, which
#: would need the bulk modulus, is never used.  The schema refuses nu > 0.5 for both.
ENGINE_POISSON_MAX = {"liggghts": 0.5, "yade": 0.5}
#: Lowest Poisson ratio each engine accepts (inclusive; None: the material rule nu > -1).
#: LIGGGHTS 3.8.0 refuses nu < 0 at run time ("0 <= poissonsRatio <= 0.5 required").
#: YADE 2023.02a checks nothing and its MindlinPhys terms, G = E / (2 (1 + nu)) and
#: 2 - nu, stay positive for -1 < nu: two spheres with nu = -0.5 carried the Hertz force
#: with E* = E / (2 (1 - nu^2)) to 1e-14 (docs/engines-yade.md).
ENGINE_POISSON_MIN = {"liggghts": 0.0, "yade": None}

#: Solid fraction used to estimate the final box edge (random close packing).
DENSE_SOLID_FRACTION = 0.62
#: The final periodic box must be at least this many largest diameters wide, so the
#: minimum-image convention holds for contacts (it needs more than 2); a network
#: with near-contacts needs (2 + epsilon) d_max, which the sweep check and the
#: network builder verify for the law in use.
MIN_BOX_DIAMETERS = 2.2

#: Safety factor of the engines' *protocol clock* (Lee et al.'s factor on the Rayleigh
#: time).  Servo rates, damping and check intervals of both decks are fixed per
#: protocol step; ``engine_options.timestep_factor`` only sets the integration step,
#: so changing it keeps the physical compression protocol (docs/scene.md).
PROTOCOL_TIMESTEP_FACTOR = 0.17

#: Default ``engine_options.timestep_factor`` of each engine (docs/scene.md, "Time
#: step").  LIGGGHTS: 0.7, which the contact bound (32 steps per Hertz period) cuts to
#: 0.6 t_R in every scene with glass beads; measured against 0.425 at N 1000-10000 and
#: over the whole size-ratio study (docs/benchmarks.md, "The longer step adopted").
#: YADE: the same 0.7 since 2026-12-18 (0.425 before), measured at N 300, 1000 and
#: 3000 with up to 8 seeds (docs/benchmarks.md, "The longer step adopted for YADE
#: too").  Kept per engine: each engine's factor was measured on its own deck.
DEFAULT_TIMESTEP_FACTOR = {"liggghts": 0.7, "yade": 0.7}

#: phi Z of a packing near jamming (0.62 x 6): the mean contact force on a sphere of
#: radius r at pressure p is 4 pi r^2 p / (phi Z) (docs/parallel-column.md eq. 17a).
PHI_Z = 3.7

#: Largest factor ``engine_options.density_scale: auto`` applies (:meth:`Scene.density_scales`).
AUTO_DENSITY_SCALE_MAX = 1000.0

#: Diameters (m) a scene may hold, every particle of every distribution: 1 um to 1 m.
#: Below 1 um adhesion, which neither deck models, governs dry contacts; above 1 m is no
#: granular material the laws were made for.  Far inside what doubles hold: 1e-120 m had
#: made <d^3> 0 (ZeroDivisionError in the counts), 1e+120 m overflowed it.
DIAMETER_RANGE = (1.0e-6, 1.0)
#: Largest lognormal sigma: a geometric standard deviation e^2 = 7.4, wider than any
#: sieved or ground granular material (Lee et al.'s glass beads: about 1.1).  Beyond,
#: the moments exp(k^2 sigma^2 / 2) overflow (sigma 400 did).
LOGNORMAL_SIGMA_MAX = 2.0
#: Smallest share of a lognormal distribution its truncation may keep (truncate >= 0.126):
#: sampling redraws the diameters outside, about 1/share draws per particle (a
#: truncate of 1e-7 kept 8e-8 and looped for minutes).
LOGNORMAL_KEPT_MIN = 0.1


def mean_contact_force(radius, pressure, phi_z=PHI_Z):
    """Mean normal force (N) on a contact of a sphere of ``radius`` (m) at ``pressure`` (Pa).

    f = 4 pi r^2 p / (phi Z) (docs/parallel-column.md eq. 17a): a sphere at the mean stress
    p shares p r^2 among its contacts.  Arrays broadcast.
    """
    return 4.0 * np.pi * np.asarray(radius) ** 2 * pressure / phi_z


def hertz_overlap(force, estar, rstar):
    """Hertz overlap (m) of a contact carrying ``force`` (N).

    delta = (3 f / (4 E* sqrt(R*)))^(2/3), with the effective modulus ``estar`` (Pa)
    and radius ``rstar`` (m) of the pair: delta = a^2 / R* with the Hertz contact radius
    a = (3 f R* / (4 E*))^(1/3) of docs/parallel-column.md eq. 17.  Arrays broadcast.
    """
    return (3.0 * np.asarray(force) / (4.0 * estar * np.sqrt(rstar))) ** (2.0 / 3.0)


def _schema():
    with resources.files("pyetc").joinpath("schemas/scene.schema.json").open() as fh:
        return json.load(fh)


def _fill_defaults(schema, data):
    """Fill ``default`` values of object properties in place (one level per object)."""
    if schema.get("type") == "object" and isinstance(data, dict):
        for key, sub in schema.get("properties", {}).items():
            if key not in data and "default" in sub:
                data[key] = copy.deepcopy(sub["default"])
            if key in data:
                _fill_defaults(sub, data[key])
        extra = schema.get("additionalProperties")
        if isinstance(extra, dict):
            for key, val in data.items():
                if key not in schema.get("properties", {}):
                    _fill_defaults(extra, val)
    elif schema.get("type") == "array" and isinstance(data, list):
        for item in data:
            _fill_defaults(schema.get("items", {}), item)
    return data


def validate_against_schema(data, schema, source, error_cls=SceneError):
    """Validate ``data`` with jsonschema; raise ``error_cls`` naming the first bad field."""
    import jsonschema

    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(data), key=lambda e: list(e.absolute_path))
    if errors:
        err = errors[0]
        path = ".".join(str(p) for p in err.absolute_path) or "(top level)"
        msg = err.message
        if err.validator == "additionalProperties":
            msg = "unknown key: " + msg
        raise error_cls(msg, source=source, field=path)


@dataclass
class Distribution:
    """A diameter distribution: ``value``, ``uniform`` [d_min, d_max] or ``lognormal``."""

    kind: str
    params: tuple

    def sample(self, rng, n):
        """Draw ``n`` diameters (m)."""
        if self.kind == "value":
            return np.full(n, self.params[0])
        if self.kind == "uniform":
            return rng.uniform(self.params[0], self.params[1], n)
        median, sigma, trunc = self.params
        d = median * np.exp(sigma * rng.standard_normal(n))
        if trunc:
            lo, hi = median * math.exp(-trunc * sigma), median * math.exp(trunc * sigma)
            bad = (d < lo) | (d > hi)
            while bad.any():
                d[bad] = median * np.exp(sigma * rng.standard_normal(int(bad.sum())))
                bad = (d < lo) | (d > hi)
        return d

    def moment(self, k):
        """Raw moment <d^k> of the diameter distribution (analytic)."""
        if self.kind == "value":
            return self.params[0] ** k
        if self.kind == "uniform":
            a, b = self.params
            if b == a:
                return a ** k
            return (b ** (k + 1) - a ** (k + 1)) / ((k + 1) * (b - a))
        median, sigma, trunc = self.params
        mu = math.log(median)
        if not trunc:
            return math.exp(k * mu + 0.5 * (k * sigma) ** 2)
        # truncated lognormal moment: ratio of normal CDFs
        from scipy.stats import norm

        t = trunc
        z = norm.cdf(t - k * sigma) - norm.cdf(-t - k * sigma)
        return math.exp(k * mu + 0.5 * (k * sigma) ** 2) * z / (norm.cdf(t) - norm.cdf(-t))

    @property
    def d_max(self):
        if self.kind == "value":
            return self.params[0]
        if self.kind == "uniform":
            return self.params[1]
        median, sigma, trunc = self.params
        return median * math.exp((trunc or 4.0) * sigma)

    @property
    def d_mean(self):
        return self.moment(1)

    def as_dict(self):
        if self.kind == "value":
            return {"value": self.params[0]}
        if self.kind == "uniform":
            return {"uniform": list(self.params)}
        return {"lognormal": {"median": self.params[0], "sigma": self.params[1],
                              "truncate": self.params[2]}}


def _check_diameter_range(log_lo, log_hi, source, field, value):
    """SceneError unless diameters exp(log_lo)..exp(log_hi) lie in :data:`DIAMETER_RANGE`.

    Logarithms, so that a lognormal's extremes are checked without overflowing.
    """
    lo, hi = DIAMETER_RANGE
    if not (math.log(lo) <= log_lo and log_hi <= math.log(hi)):
        raise SceneError(f"diameters must lie between {lo:g} and {hi:g} m (DIAMETER_RANGE)",
                         source=source, field=field, value=value)


def lognormal_kept_share(truncate):
    """Share of a lognormal distribution inside median exp(+-truncate sigma): erf(t / sqrt 2)."""
    return math.erf(truncate / math.sqrt(2.0))


def _distribution(spec, source, where):
    kind, val = next(iter(spec.items()))
    if kind == "value":
        if not (isinstance(val, (int, float)) and val > 0 and math.isfinite(val)):
            raise SceneError("diameter must be a positive number (m)", source=source,
                             field=f"{where}.value", value=val)
        _check_diameter_range(math.log(val), math.log(val), source, f"{where}.value", val)
        return Distribution("value", (float(val),))
    if kind == "uniform":
        a, b = val
        if not (a > 0 and b >= a):
            raise SceneError("uniform diameter range needs 0 < d_min <= d_max (m)", source=source,
                             field=f"{where}.uniform", value=val)
        _check_diameter_range(math.log(a), math.log(b), source, f"{where}.uniform", val)
        return Distribution("uniform", (float(a), float(b)))
    median, sigma = val["median"], val["sigma"]
    trunc = float(val.get("truncate", 3.0))
    if not median > 0:
        raise SceneError("lognormal median diameter must be positive (m)", source=source,
                         field=f"{where}.lognormal.median", value=median)
    if sigma > LOGNORMAL_SIGMA_MAX:
        raise SceneError(f"lognormal sigma must be at most {LOGNORMAL_SIGMA_MAX:g} (a geometric "
                         f"standard deviation of {math.exp(LOGNORMAL_SIGMA_MAX):.2g})",
                         source=source, field=f"{where}.lognormal.sigma", value=sigma)
    kept = lognormal_kept_share(trunc)
    if kept < LOGNORMAL_KEPT_MIN:
        from scipy.stats import norm

        t_min = float(norm.ppf(0.5 + 0.5 * LOGNORMAL_KEPT_MIN))
        raise SceneError(f"lognormal truncate keeps {kept:.2g} of the distribution; at least "
                         f"{LOGNORMAL_KEPT_MIN:g} is needed (truncate >= {t_min:.3g})",
                         source=source, field=f"{where}.lognormal.truncate", value=trunc)
    log_m = math.log(median)
    _check_diameter_range(log_m - trunc * sigma, log_m + trunc * sigma, source,
                          f"{where}.lognormal", val)
    return Distribution("lognormal", (float(median), float(sigma), trunc))


@dataclass
class Component:
    material: str
    volume_fraction: float
    diameter: Distribution


@dataclass
class Scene:
    """A validated scene.  Build with :func:`load_scene` or :func:`scene_from_dict`."""

    name: str
    engine: str
    seed: int
    particles: int
    boundary: str
    materials: dict
    components: list
    compression: dict
    engine_options: dict
    source: str = None
    #: the material F and R_D refer to, when the scene names it (:meth:`conductive_material`)
    conductive: str = None
    raw: dict = field(default_factory=dict)

    # ----------------------------------------------------- derived quantities
    @property
    def material_names(self):
        return list(self.materials)

    def counts(self):
        """Particle count per component.

        Counts are proportional to volume_fraction / <d^3>; the total is the
        rounded counts topped up to reach ``particles`` (rounding may exceed it by
        a particle or two), every non-zero component holding at least one.
        """
        w = np.array([c.volume_fraction / c.diameter.moment(3) for c in self.components])
        w = w / w.sum()
        n = np.where(w > 0, np.maximum(1, np.round(w * self.particles)), 0).astype(int)
        while n.sum() < self.particles:
            k = int(np.argmax(w * (n.sum() + 1) - n))
            n[k] += 1
        return n

    def materials_in_use(self):
        """Names of the materials of the components with a positive volume fraction.

        In the order of :attr:`materials`.  A component with volume fraction 0
        places no particles (:meth:`counts`), so its material is not in use.
        """
        used = {c.material for c in self.components if c.volume_fraction > 0}
        return [n for n in self.materials if n in used]

    def mean_diameter(self, material):
        """Mean diameter (m) of the particles of ``material``.

        Number-weighted over its components: each component's mean <d> weighted by
        its expected particle count, proportional to volume_fraction / <d^3> as in
        :meth:`counts` (the mean a count of the particles would give, and for one
        component its distribution's mean).  Components with volume fraction 0
        place no particles and do not count.
        """
        comps = [c for c in self.components if c.material == material and c.volume_fraction > 0]
        w = np.array([c.volume_fraction / c.diameter.moment(3) for c in comps])
        d = np.array([c.diameter.d_mean for c in comps])
        return float(np.sum(w * d) / np.sum(w))

    def conductive_material(self):
        """The material Lee et al.'s F and R_D refer to: the scene's ``conductive`` when
        it names one (a sweep's, also where none of it is placed, as at F = 0), else
        the best thermal conductor in use.  A declared material no component uses
        is not chosen, however conductive."""
        if self.conductive:
            return self.conductive
        return max(self.materials_in_use(), key=lambda m: self.materials[m]["conductivity"])

    def size_ratio(self):
        """R_D = mean diameter of the insulating over the conductive material (Lee et al.).

        The conductive material is :meth:`conductive_material`, the insulating one the
        least conductive other material in use; each material's diameter is
        :meth:`mean_diameter`.  NaN unless both are in use.
        """
        cond = self.conductive_material()
        used = self.materials_in_use()
        others = {m: self.materials[m]["conductivity"] for m in used if m != cond}
        if cond not in used or not others:
            return float("nan")
        lo = min(others, key=others.get)
        return self.mean_diameter(lo) / self.mean_diameter(cond)

    def conductive_fraction(self):
        """F = share of the solid volume held by :meth:`conductive_material` (0 when the
        scene names a conductive material it places none of)."""
        cond = self.conductive_material()
        return float(sum(c.volume_fraction for c in self.components if c.material == cond))

    def sample_particles(self):
        """Diameters (m) and material indices of all particles, seeded, component by component.

        Drawn with ``default_rng(seed)`` in scene order, not shuffled (docs/scene.md).

        Returns
        -------
        diameters : (N,) float array
        material : (N,) int array (index into :attr:`material_names`)
        """
        rng = np.random.default_rng(self.seed)
        names = self.material_names
        ds, ms = [], []
        for comp, n in zip(self.components, self.counts()):
            ds.append(comp.diameter.sample(rng, int(n)))
            ms.append(np.full(int(n), names.index(comp.material)))
        d = np.concatenate(ds)
        m = np.concatenate(ms)
        return d, m

    def solid_volume_estimate(self):
        n = self.counts()
        return float(sum(k * math.pi / 6 * c.diameter.moment(3) for c, k in zip(self.components, n)))

    def box_estimate(self, solid_fraction=DENSE_SOLID_FRACTION):
        """Edge (m) of the cube holding the solids at ``solid_fraction``."""
        return (self.solid_volume_estimate() / solid_fraction) ** (1.0 / 3.0)

    def d_max(self):
        return max(c.diameter.d_max for c in self.components if c.volume_fraction > 0)

    def rayleigh_times(self, scales=None):
        """Rayleigh time (s) of each material in use at its smallest radius (docs/scene.md, time step).

        t_R = pi r sqrt(rho s / G) / (0.1631 nu + 0.8766), ``s`` the density scale of
        the material (``scales`` maps names to factors; default: none).
        """
        out = {}
        for name, rmin in self.smallest_radii().items():
            m = self.materials[name]
            rho = m["density"] * (scales or {}).get(name, 1.0)
            out[name] = (math.pi * rmin * math.sqrt(rho / m["shear_modulus"])
                         / (0.1631 * m["poisson"] + 0.8766))
        return out

    def smallest_radii(self):
        """Smallest radius (m) of each material in use, in scene order of the components.

        A lognormal distribution's smallest is its truncation point.
        """
        out = {}
        for comp in self.components:
            if comp.volume_fraction <= 0:
                continue
            d = comp.diameter
            rmin = 0.5 * (d.params[0] if d.kind != "lognormal"
                          else d.params[0] * math.exp(-d.params[2] * d.params[1]))
            out[comp.material] = min(rmin, out.get(comp.material, math.inf))
        return out

    def rayleigh_timestep(self, scales=None):
        """Smallest Rayleigh time over the materials in use (s), with density scaling.

        ``scales`` maps material names to density factors (default: the scene's,
        :meth:`density_scales`).
        """
        return min(self.rayleigh_times(self.density_scales() if scales is None
                                       else scales).values())

    def protocol_timestep(self, scales=None):
        """The protocol clock dt0 (s): the unit of servo gains, damping rates and chunks.

        PROTOCOL_TIMESTEP_FACTOR (Lee et al.'s 0.17) x the smallest Rayleigh time of the
        materials in use with density factors ``scales`` (default: none).  The decks
        set their compression protocol per dt0, so a longer integration step
        (:meth:`timestep`) integrates the same physical protocol more coarsely
        (docs/scene.md, "Time step").
        """
        return PROTOCOL_TIMESTEP_FACTOR * min(self.rayleigh_times(scales).values())

    def stiffest_material(self, among=None):
        """Name of the material with the largest shear modulus.

        ``among`` restricts the choice to these names (default: the materials in
        use, :meth:`materials_in_use`; a declared material no particle has must not
        take the density scale or give the walls its stiffness).
        """
        names = self.materials_in_use() if among is None else among
        return max(names, key=lambda k: self.materials[k]["shear_modulus"])

    def density_scales(self, option=None):
        """Density multiplier of every material (docs/scene.md, "Mass scaling").

        ``engine_options.density_scale`` multiplies the density of the stiffest
        material in use.  ``"auto"`` chooses the factor that gives the stiffest material in
        use the shortest Rayleigh time of the other materials in use, at most
        :data:`AUTO_DENSITY_SCALE_MAX` (1 for a single material: a uniform mass
        scale only stretches time).  Without gravity the static state does not
        depend on mass; the path to it does.

        Parameters
        ----------
        option : float or "auto", optional
            Used instead of ``engine_options.density_scale`` (benchmarks).

        Returns
        -------
        dict
            material name -> factor (1.0 for all but at most one material).
        """
        opt = self.engine_options.get("density_scale", 1.0) if option is None else option
        out = {n: 1.0 for n in self.materials}
        if opt != "auto":
            out[self.stiffest_material()] = float(opt)
            return out
        times = self.rayleigh_times()
        if len(times) > 1:
            stiff = self.stiffest_material(times)
            others = min(t for k, t in times.items() if k != stiff)
            out[stiff] = float(min(AUTO_DENSITY_SCALE_MAX, max(1.0, (others / times[stiff]) ** 2)))
        return out

    def density_scale(self, material):
        """Density multiplier for ``material`` (:meth:`density_scales`)."""
        return self.density_scales()[material]

    def contact_periods(self, scales=None):
        """Hertz contact period (s) of each pair of materials in use at the target pressure.

        For the smallest sphere of each material (radius r_a, r_b) the contact
        carries the mean force f = 4 pi min(r_a, r_b)^2 p / (phi Z) (a sphere at the
        mean stress shares p r^2 among its contacts; a large sphere has
        (r_large / r_small)^2 times more small neighbours, so each of them again
        carries about p r_small^2); its overlap is
        delta = (3 f / (4 E* sqrt(R*)))^(2/3), its tangent stiffness
        k = 2 E* sqrt(R* delta), and its period T = 2 pi sqrt(m* / k) with the
        reduced mass m* of the two spheres (densities x ``scales``).  This is the
        time scale the integrator has to resolve at the end state, the stiffest and
        lightest contact of the scene (docs/scene.md, "Time step").

        Returns
        -------
        dict
            (material_a, material_b) -> period (s), a <= b in scene order.
        """
        p = float(self.compression["pressure"])
        smallest = self.smallest_radii()
        names = [n for n in self.material_names if n in smallest]
        out = {}
        for ia, a in enumerate(names):
            for b in names[ia:]:
                ma, mb = self.materials[a], self.materials[b]
                ra, rb = smallest[a], smallest[b]
                estar = 1.0 / ((1.0 - ma["poisson"] ** 2) / ma["young"]
                               + (1.0 - mb["poisson"] ** 2) / mb["young"])
                rstar = ra * rb / (ra + rb)
                delta = float(hertz_overlap(mean_contact_force(min(ra, rb), p), estar, rstar))
                k = 2.0 * estar * math.sqrt(rstar * delta)
                mass = [m["density"] * (scales or {}).get(n, 1.0) * 4.0 / 3.0 * math.pi * r ** 3
                        for m, n, r in ((ma, a, ra), (mb, b, rb))]
                mstar = mass[0] * mass[1] / (mass[0] + mass[1])
                out[(a, b)] = 2.0 * math.pi * math.sqrt(mstar / k)
        return out

    def contact_timestep(self, scales=None):
        """Shortest contact period over ``engine_options.steps_per_contact`` (s)."""
        return (min(self.contact_periods(scales).values())
                / float(self.engine_options["steps_per_contact"]))

    def timestep(self, scales=None):
        """Integration step (s), docs/scene.md "Time step".

        The smaller of ``timestep_factor`` x the Rayleigh time and the shortest Hertz
        contact period at the target pressure over ``steps_per_contact``, both with
        density scaling (``scales``; default: the scene's, :meth:`density_scales`).
        """
        if scales is None:
            scales = self.density_scales()
        return min(self.engine_options["timestep_factor"] * self.rayleigh_timestep(scales),
                   self.contact_timestep(scales))

    def summary(self):
        """Scalars stored with every packing made from this scene."""
        return {
            "scene_name": self.name,
            "seed": self.seed,
            "boundary": self.boundary,
            "size_ratio": self.size_ratio(),
            "conductive_material": self.conductive_material(),
            "conductive_fraction": self.conductive_fraction(),
            "target_pressure": float(self.compression["pressure"]),
            "pressure_tolerance": float(self.compression["tolerance"]),
            "n_requested": int(self.particles),
        }

    def as_dict(self):
        """The scene with defaults filled in (for provenance)."""
        return copy.deepcopy(self.raw)

    def to_yaml(self):
        return yaml.safe_dump(self.as_dict(), sort_keys=False)

    def digest(self):
        return hashlib.sha256(json.dumps(self.raw, sort_keys=True).encode()).hexdigest()[:16]


def _refuse_non_finite(obj, source, where=""):
    """NaN and infinity pass the schema's bounds (every comparison with NaN is false)."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            _refuse_non_finite(v, source, f"{where}.{k}" if where else str(k))
    elif isinstance(obj, list):
        for k, v in enumerate(obj):
            _refuse_non_finite(v, source, f"{where}.{k}")
    elif isinstance(obj, float) and not math.isfinite(obj):
        raise SceneError("must be a finite number", source=source, field=where, value=obj)


def _check_engine_poisson(name, nu, engine, source):
    """SceneError naming ``materials.<name>.poisson`` when ``engine`` refuses ``nu``
    (:data:`ENGINE_POISSON_MIN`, :data:`ENGINE_POISSON_MAX`): before the run, not at it."""
    hi, lo = ENGINE_POISSON_MAX[engine], ENGINE_POISSON_MIN[engine]
    if nu > hi:
        raise SceneError(f"Poisson ratio above {hi} is not accepted by {engine} "
                         f"(set e.g. poisson: {hi})",
                         source=source, field=f"materials.{name}.poisson", value=nu)
    if lo is not None and nu < lo:
        raise SceneError(f"Poisson ratio below {lo} is not accepted by {engine} "
                         f"(its Hertz-Mindlin model requires {lo} <= poisson <= {hi})",
                         source=source, field=f"materials.{name}.poisson", value=nu)


def scene_from_dict(data, *, source=None, engine=None):
    """Validate a scene mapping and return a :class:`Scene`.

    Parameters
    ----------
    data : dict
        Parsed YAML.
    source : str, optional
        File name used in error messages.
    engine : str, optional
        Override of the scene's ``engine``.
    """
    if not isinstance(data, dict):
        raise SceneError("a scene must be a mapping", source=source, value=type(data).__name__)
    data = copy.deepcopy(data)
    if engine is not None:
        data["engine"] = engine
    _refuse_non_finite(data, source)
    schema = _schema()
    validate_against_schema(data, schema, source)
    _fill_defaults(schema, data)
    # after the engine override: the default step depends on the engine that runs it
    data["engine_options"].setdefault("timestep_factor", DEFAULT_TIMESTEP_FACTOR[data["engine"]])

    materials = {}
    for name, spec in data["materials"].items():
        materials[name] = resolve_material(name, spec, source=source)
    eng = data["engine"]
    for name, m in materials.items():
        _check_engine_poisson(name, m["poisson"], eng, source)

    comps = []
    for k, c in enumerate(data["components"]):
        where = f"components.{k}"
        if c["material"] not in materials:
            raise SceneError(f"unknown material; defined are {sorted(materials)}", source=source,
                             field=f"{where}.material", value=c["material"])
        comps.append(Component(c["material"], float(c["volume_fraction"]),
                               _distribution(c["diameter"], source, f"{where}.diameter")))
    total = sum(c.volume_fraction for c in comps)
    if abs(total - 1.0) > 1e-6:
        raise SceneError("volume fractions of the components must sum to 1", source=source,
                         field="components.*.volume_fraction", value=round(total, 9))
    if not any(c.volume_fraction > 0 for c in comps):
        raise SceneError("no component has a positive volume fraction", source=source,
                         field="components")
    conductive = data.get("conductive")
    if conductive is not None and conductive not in materials:
        raise SceneError(f"unknown material; defined are {sorted(materials)}", source=source,
                         field="conductive", value=conductive)
    # materials no component uses are kept: harmless, and a sweep declares the same ones
    # in every scene
    scene = Scene(name=data["name"], engine=eng, seed=int(data["seed"]),
                  particles=int(data["particles"]), boundary=data["boundary"],
                  materials=materials, components=comps, compression=data["compression"],
                  engine_options=data["engine_options"], source=source, raw=data,
                  conductive=conductive)
    edge = scene.box_estimate()
    if edge < MIN_BOX_DIAMETERS * scene.d_max():
        raise SceneError(
            f"the packed box (about {edge:.3g} m wide) is smaller than {MIN_BOX_DIAMETERS} largest "
            f"diameters ({scene.d_max():.3g} m); raise the particle count",
            source=source, field="particles", value=scene.particles)
    dt = scene.timestep()
    if not (math.isfinite(dt) and dt > 0):
        # a density scale of 1e-300 makes the masses, and so the step, underflow to 0:
        # the decks' step arithmetic then divided by zero (a traceback from render)
        scale = data["engine_options"].get("density_scale", 1.0)
        field, value = (("engine_options.density_scale", scale) if scale != "auto" and scale < 1
                        else ("materials", {n: m.get("density") for n, m in materials.items()}))
        raise SceneError(f"the time step comes out as {dt!r} s: the particles' masses (density "
                         "x density scale) underflow", source=source, field=field, value=value)
    return scene


def load_scene(path, *, engine=None):
    """Load and validate a YAML scene file."""
    path = os.fspath(path)
    data = read_yaml(path, what="scene file", error=lambda msg: SceneError(msg, source=path))
    return scene_from_dict(data, source=path, engine=engine)
