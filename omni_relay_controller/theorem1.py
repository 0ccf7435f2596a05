"""Theorem 1 of the paper: conditions (8)-(10), the region (12) and inverse problems.

Reading (READING.md, "Theorem 1"), checked against the proof (14)-(17):

* (8)-(10) are the bounds on V1', V2' of the proof evaluated at V1 = delta1, V2 = delta2
  and multiplied through by mu1 mu2 (m + dm) (for V1) and mu2 (I + dI) (for V2); they
  must be <= -eps < 0, i.e. the left-hand side (LHS) must be strictly negative.
* ``v|v mu2 (m +- dm0) - h mu1 mu2|`` is the larger over both signs, and likewise
  ``v|v (I +- dI0) - 2a^2 h mu2|``; ``a`` is L, ``2n mu_F / R`` is c_F and ``2a^2 h`` is
  the yaw damping h_rotation = 2L^2h of :func:`omni_msgs_config.params.model_coefficients`
  (so the ``n_wheel`` coefficient model flows through).
* xi1/eta1/psi1 and xi2/eta2/psi2 (the printed ``^1_max``, ``^2_max``) bound the first
  and second derivatives of the reference (see :mod:`omni_msgs_config.references`).
* Theorem 1 also assumes v > 1 and Section 2 assumes dm0 < m, dI0 < I; :func:`evaluate`
  checks them and never passes a configuration that breaks them.

Units. The LHS of (8), (9) are forces times mu1^2 mu2 (N*s^3) and the LHS of (10) a
torque times mu2^2 (N*m*s^2). A report gives them "in the units of the config's sigma":
for ``sigma_unit: newton`` as they are; for ``sigma_unit: volt`` every LHS computed in SI
is divided by kappa = n k2 / (R Ra) (V*s^3, V*s^2). The division is by a positive
number, so the sign, and hence the verdict, does not depend on the unit.

Structure used by the inverse problems. For real a and b >= 0,
max(|a + b|, |a - b|) = |a| + b, so the +- term equals
v|v mu2 m - h mu1 mu2| + v^2 mu2 dm0 (resp. v|v I - 2L^2 h mu2| + v^2 dI0): there is no
piecewise switch in dm0 or dI0. Every LHS is therefore affine in each of sigma_i,
delta1 (for a fixed delta2), delta2 (in (10)), dm0 and dI0, and each inverse problem has a
closed form. Because the conditions are strict, the bounds found are suprema (or an
infimum for sigma): the boundary value itself makes the LHS exactly 0 and fails.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from omni_msgs_config.params import Config, RelayGains, TheoremRegion
from omni_msgs_config.references import DerivativeBounds, make_reference
from omni_relay_controller.relay_law import sigma_generalized, sliding_variables


def in_initial_region(errors, rates, gains: RelayGains, region: TheoremRegion):
    """Whether initial errors (11) satisfy (12), read with (13) as (16).

    max(|x1|, |x2|, |z1|, |z2|) < delta1 and max(|x3|, |z3|) < delta2, with
    z1 = v x1 + mu1 x1', z2 = v x2 + mu1 x2', z3 = v x3 + mu2 x3'. ``errors`` and
    ``rates`` are 3-sequences of floats or of arrays (a batch).
    """
    z = sliding_variables(errors, rates, gains)
    translation = np.maximum.reduce([np.abs(errors[0]), np.abs(errors[1]),
                                     np.abs(z[0]), np.abs(z[1])])
    rotation = np.maximum(np.abs(errors[2]), np.abs(z[2]))
    return (translation < region.delta_translation) & (rotation < region.delta_rotation)


# ---------------------------------------------------------------------------------------
# Inputs and the direct transcription of (8)-(10)
# ---------------------------------------------------------------------------------------

#: Units of sigma1, sigma2, sigma3 and of the LHS of (8), (9), (10) for each sigma_unit.
SIGMA_UNITS = {'newton': ('N', 'N', 'N*m'), 'volt': ('V', 'V', 'V')}
LHS_UNITS = {'newton': ('N*s^3', 'N*s^3', 'N*m*s^2'), 'volt': ('V*s^3', 'V*s^3', 'V*s^2')}


@dataclass(frozen=True)
class TheoremInputs:
    """Every number (8)-(10) use, in SI; ``sigma`` is also kept in the config's unit.

    v, mu1 (s), mu2 (s): gains of (13); sigma_newton: (N, N, N*m); delta1 (m), delta2
    (rad): region (12); m, m_d (kg), inertia I (kg*m^2), h (N*s/m), c_F = 2n mu_F / R
    (N*s/m), h_rotation = 2L^2 h (N*m*s): coefficients of (2); dm0 (kg), dI0 (kg*m^2):
    uncertainty bounds; bounds: reference derivative bounds; kappa: N per motor volt.
    """

    v: float
    mu1: float
    mu2: float
    sigma: tuple
    sigma_unit: str
    sigma_newton: tuple
    kappa: float
    delta1: float
    delta2: float
    m: float
    m_d: float
    inertia: float
    h: float
    c_F: float
    h_rotation: float
    dm0: float
    dI0: float
    bounds: DerivativeBounds
    coefficient_model: str
    reference_type: str

    def to_si(self, value: float) -> float:
        """Convert a force-like number from the config's sigma unit to SI (kappa for volt)."""
        return value * self.kappa if self.sigma_unit == 'volt' else value

    def from_si(self, value: float) -> float:
        """Convert an SI force-like number (or LHS) to the config's sigma unit."""
        return value / self.kappa if self.sigma_unit == 'volt' else value

    def as_dict(self) -> dict:
        """JSON-ready mapping (the bounds as a named mapping)."""
        data = dataclasses.asdict(self)
        data['bounds'] = self.bounds._asdict()
        data['sigma'] = list(self.sigma)
        data['sigma_newton'] = list(self.sigma_newton)
        return data


def theorem_inputs(config: Config) -> TheoremInputs:
    """Collect the numbers of (8)-(10) from a config (sigma converted to N, N, N*m)."""
    coeff = config.coefficients
    gains = config.gains
    return TheoremInputs(
        v=gains.v, mu1=gains.mu_translation, mu2=gains.mu_rotation,
        sigma=tuple(gains.sigma), sigma_unit=gains.sigma_unit,
        sigma_newton=sigma_generalized(gains, coeff.kappa), kappa=coeff.kappa,
        delta1=config.theorem.delta_translation, delta2=config.theorem.delta_rotation,
        m=coeff.mass, m_d=coeff.m_d, inertia=coeff.inertia, h=coeff.h, c_F=coeff.c_F,
        h_rotation=coeff.h_rotation, dm0=config.uncertainty.delta_mass_bound,
        dI0=config.uncertainty.delta_inertia_bound,
        bounds=make_reference(config.reference).bounds(),
        coefficient_model=config.robot.coefficient_model,
        reference_type=config.reference.type)


def _lhs_translation(p: TheoremInputs, own1: float, own2: float, other1: float,
                     sigma_n: float) -> float:
    """LHS of (8) (own = xi, other = eta, sigma1) or (9) (own = eta, other = xi, sigma2), N*s^3.

    A literal transcription of the printed inequality, the +- term taken as the larger
    of both signs; the closed forms of the inverse problems are checked against it.
    """
    v, mu1, mu2 = p.v, p.mu1, p.mu2
    mass_hi = p.m + p.dm0
    worst_abs = max(abs(v * mu2 * (p.m + sign * p.dm0) - p.h * mu1 * mu2)
                    for sign in (1.0, -1.0))
    coeff_delta1 = (v * mu2 * mass_hi - p.h * mu1 * mu2 + v * worst_abs
                    + p.m_d * mu1 * ((1 + v) ** 2 * p.delta2 + mu2 * (1 + v) * p.bounds.psi1)
                    + p.c_F * mu1 * mu2 * (1 + v))
    return (coeff_delta1 * p.delta1
            + mu1 ** 2 * p.m_d * (1 + v) * other1 * p.delta2
            + mu1 ** 2 * mu2 * (mass_hi * own2 + p.h * own1
                                + (p.m_d * p.bounds.psi1 + p.c_F) * other1 - sigma_n))


def lhs8_si(p: TheoremInputs) -> float:
    """Left-hand side of (8) in N*s^3 (must be < 0)."""
    b = p.bounds
    return _lhs_translation(p, b.xi1, b.xi2, b.eta1, p.sigma_newton[0])


def lhs9_si(p: TheoremInputs) -> float:
    """Left-hand side of (9) in N*s^3 (must be < 0): (8) with xi <-> eta and sigma2."""
    b = p.bounds
    return _lhs_translation(p, b.eta1, b.eta2, b.xi1, p.sigma_newton[1])


def lhs10_si(p: TheoremInputs) -> float:
    """Left-hand side of (10) in N*m*s^2 (must be < 0); 2a^2h is h_rotation = 2L^2h."""
    v, mu2 = p.v, p.mu2
    worst_abs = max(abs(v * (p.inertia + sign * p.dI0) - p.h_rotation * mu2)
                    for sign in (1.0, -1.0))
    return ((v * (p.inertia + p.dI0) - p.h_rotation * mu2 + v * worst_abs) * p.delta2
            + mu2 ** 2 * ((p.inertia + p.dI0) * p.bounds.psi2
                          + p.h_rotation * p.bounds.psi1 - p.sigma_newton[2]))


def lhs_si(p: TheoremInputs) -> tuple:
    """(lhs8, lhs9, lhs10) in SI units (N*s^3, N*s^3, N*m*s^2)."""
    return lhs8_si(p), lhs9_si(p), lhs10_si(p)


# ---------------------------------------------------------------------------------------
# Closed-form affine structure
# ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class _TranslationTerms:
    """(8) or (9) as (a0 + a1 delta2) delta1 + d delta2 + mu1^2 mu2 (c - sigma)."""

    a0: float
    a1: float
    d: float
    c: float


def _translation_terms(p: TheoremInputs, axis: int) -> _TranslationTerms:
    """Closed-form coefficients of (8) (axis 0) or (9) (axis 1), SI.

    With max(|a + b|, |a - b|) = |a| + b (b = v mu2 dm0 >= 0):
    a0 = v mu2 (m + dm0) - h mu1 mu2 + v (|v mu2 m - h mu1 mu2| + v mu2 dm0)
         + m_d mu1 mu2 (1 + v) psi1 + c_F mu1 mu2 (1 + v),
    a1 = m_d mu1 (1 + v)^2, d = mu1^2 m_d (1 + v) other1,
    c = (m + dm0) own2 + h own1 + (m_d psi1 + c_F) other1.
    """
    v, mu1, mu2, b = p.v, p.mu1, p.mu2, p.bounds
    own1, own2, other1 = (b.xi1, b.xi2, b.eta1) if axis == 0 else (b.eta1, b.eta2, b.xi1)
    a0 = (v * mu2 * (p.m + p.dm0) - p.h * mu1 * mu2
          + v * (abs(v * mu2 * p.m - p.h * mu1 * mu2) + v * mu2 * p.dm0)
          + p.m_d * mu1 * mu2 * (1 + v) * b.psi1 + p.c_F * mu1 * mu2 * (1 + v))
    return _TranslationTerms(
        a0=a0, a1=p.m_d * mu1 * (1 + v) ** 2, d=mu1 ** 2 * p.m_d * (1 + v) * other1,
        c=(p.m + p.dm0) * own2 + p.h * own1 + (p.m_d * b.psi1 + p.c_F) * other1)


def _rotation_terms(p: TheoremInputs) -> tuple:
    """(10) as bb delta2 + mu2^2 (c3 - sigma3): returns (bb, c3), SI.

    bb = v (I + dI0) - 2L^2 h mu2 + v (|v I - 2L^2 h mu2| + v dI0),
    c3 = (I + dI0) psi2 + 2L^2 h psi1.
    """
    v, mu2 = p.v, p.mu2
    bb = (v * (p.inertia + p.dI0) - p.h_rotation * mu2
          + v * (abs(v * p.inertia - p.h_rotation * mu2) + v * p.dI0))
    c3 = (p.inertia + p.dI0) * p.bounds.psi2 + p.h_rotation * p.bounds.psi1
    return bb, c3


def sigma_required_si(p: TheoremInputs) -> tuple:
    """Thresholds (N, N, N*m) that sigma1..3 must exceed for (8)-(10) to hold.

    Each LHS is linear in its sigma with coefficient -mu1^2 mu2 ((8), (9)) or -mu2^2
    ((10)), so sigma_i > (a0 + a1 delta2) delta1 / (mu1^2 mu2) + d delta2 / (mu1^2 mu2) + c
    and sigma3 > bb delta2 / mu2^2 + c3. The value may be <= 0, in which case every
    sigma > 0 satisfies the condition.
    """
    out = []
    k = p.mu1 ** 2 * p.mu2
    for axis in (0, 1):
        t = _translation_terms(p, axis)
        out.append(((t.a0 + t.a1 * p.delta2) * p.delta1 + t.d * p.delta2) / k + t.c)
    bb, c3 = _rotation_terms(p)
    out.append(bb * p.delta2 / p.mu2 ** 2 + c3)
    return tuple(out)


# ---------------------------------------------------------------------------------------
# The report
# ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TheoremReport:
    """Verdict of Theorem 1 for one configuration.

    lhs8, lhs9, lhs10 and margin8/9/10 (= -lhs, > 0 means satisfied) are in the units
    of the config's sigma (``lhs_unit``; SI values in ``lhs_newton``). ``sigma_min`` is
    the infimum of each sigma over the values that satisfy its condition (the sigma
    must be strictly above it; clipped at 0 since sigma > 0), in ``sigma_unit`` and in
    ``sigma_min_newton`` (N, N, N*m). ``satisfied`` is v > 1, dm0 < m, dI0 < I and
    lhs < 0 for all three; ``failures`` lists one readable reason per broken condition.
    """

    inputs: TheoremInputs
    lhs8: float
    lhs9: float
    lhs10: float
    margin8: float
    margin9: float
    margin10: float
    lhs_unit: tuple
    lhs_newton: tuple
    v_gt_1: bool
    mass_bound_ok: bool
    inertia_bound_ok: bool
    conditions_hold: bool
    satisfied: bool
    sigma_min: tuple
    sigma_min_newton: tuple
    sigma_unit: str
    failures: tuple

    def as_dict(self) -> dict:
        """JSON-ready mapping."""
        data = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        data['inputs'] = self.inputs.as_dict()
        for key in ('lhs_unit', 'lhs_newton', 'sigma_min', 'sigma_min_newton', 'failures'):
            data[key] = list(data[key])
        return data


def _fmt(value: float) -> str:
    return f'{value:.4g}'


def evaluate(config: Config) -> TheoremReport:
    """Evaluate the hypotheses of Theorem 1 and the conditions (8)-(10) for ``config``."""
    p = theorem_inputs(config)
    si = lhs_si(p)
    lhs = tuple(p.from_si(x) for x in si)
    required_si = sigma_required_si(p)
    sigma_min_newton = tuple(max(x, 0.0) for x in required_si)
    sigma_min = tuple(p.from_si(x) for x in sigma_min_newton)
    units = SIGMA_UNITS[p.sigma_unit]
    lhs_unit = LHS_UNITS[p.sigma_unit]
    failures = []
    if not p.v > 1.0:
        failures.append(f'v = {p.v:g} does not satisfy v > 1 (Theorem 1\'s hypothesis): '
                        f'(8)-(10) alone do not prove convergence')
    mass_ok = p.dm0 < p.m
    inertia_ok = p.dI0 < p.inertia
    if not mass_ok:
        failures.append(f'dm0 = {p.dm0:g} kg is not below m = {p.m:g} kg (Section 2)')
    if not inertia_ok:
        failures.append(f'dI0 = {p.dI0:g} kg*m^2 is not below I = {p.inertia:g} kg*m^2 '
                        f'(Section 2)')
    for i, (number, value) in enumerate(zip((8, 9, 10), lhs)):
        if value < 0.0:
            continue
        failures.append(f'({number}) fails: lhs{number} = {value:+.3g} {lhs_unit[i]} >= 0: '
                        f'sigma{i + 1} = {p.sigma[i]:g} {units[i]} is not above the '
                        f'{_fmt(sigma_min[i])} {units[i]} it needs')
    conditions = all(value < 0.0 for value in lhs)
    return TheoremReport(
        inputs=p, lhs8=lhs[0], lhs9=lhs[1], lhs10=lhs[2],
        margin8=-lhs[0], margin9=-lhs[1], margin10=-lhs[2], lhs_unit=lhs_unit,
        lhs_newton=si, v_gt_1=p.v > 1.0, mass_bound_ok=mass_ok,
        inertia_bound_ok=inertia_ok, conditions_hold=conditions,
        satisfied=conditions and p.v > 1.0 and mass_ok and inertia_ok,
        sigma_min=sigma_min, sigma_min_newton=sigma_min_newton, sigma_unit=p.sigma_unit,
        failures=tuple(failures))


def sigma_min(config: Config) -> tuple:
    """Infimum of sigma1, sigma2, sigma3 satisfying (8), (9), (10), in the config's unit.

    Closed form of :func:`sigma_required_si` (the other gains, the region and the
    uncertainty as configured), clipped at 0, converted by 1/kappa for a volt config.
    Any sigma strictly above it satisfies its condition.
    """
    return evaluate(config).sigma_min


# ---------------------------------------------------------------------------------------
# Inverse problems: region and uncertainty
# ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Interval:
    """Set of values x >= lower (or > lower), x < upper solving ``slope x + intercept < 0``.

    ``status`` is ``bounded`` (upper finite: ``upper`` is a supremum, not attained),
    ``unbounded`` (upper = inf) or ``empty`` (no admissible value; lower = upper = nan).
    """

    lower: float
    upper: float
    status: str

    @property
    def supremum(self) -> float:
        """Upper end (inf when unbounded, nan when empty)."""
        return self.upper

    def as_dict(self) -> dict:
        """JSON-ready mapping: inf and nan become None (``status`` says which)."""
        def clean(x):
            return x if math.isfinite(x) else None
        return {'lower': clean(self.lower), 'upper': clean(self.upper), 'status': self.status}


EMPTY = Interval(math.nan, math.nan, 'empty')


def solve_affine(slope: float, intercept: float, lower: float = 0.0) -> Interval:
    """{x > lower : slope x + intercept < 0} as an :class:`Interval` (closed form).

    slope > 0: x < -intercept/slope; slope = 0: all x if intercept < 0, else none;
    slope < 0: x > -intercept/slope (unbounded above).
    """
    if slope > 0.0:
        root = -intercept / slope
        return Interval(lower, root, 'bounded') if root > lower else EMPTY
    if slope == 0.0:
        return Interval(lower, math.inf, 'unbounded') if intercept < 0.0 else EMPTY
    return Interval(max(lower, -intercept / slope), math.inf, 'unbounded')


def _intersect(a: Interval, b: Interval) -> Interval:
    if a.status == 'empty' or b.status == 'empty':
        return EMPTY
    lower, upper = max(a.lower, b.lower), min(a.upper, b.upper)
    if not upper > lower:
        return EMPTY
    return Interval(lower, upper, 'unbounded' if math.isinf(upper) else 'bounded')


def delta2_interval(p: TheoremInputs) -> Interval:
    """delta2 values satisfying (10): bb delta2 + mu2^2 (c3 - sigma3) < 0, delta2 > 0."""
    bb, c3 = _rotation_terms(p)
    return solve_affine(bb, p.mu2 ** 2 * (c3 - p.sigma_newton[2]))


def delta1_interval(p: TheoremInputs, delta2: float) -> Interval:
    """delta1 values satisfying (8) and (9) for a fixed delta2 (> 0).

    For fixed delta2 each is (a0 + a1 delta2) delta1 + [d delta2 + mu1^2 mu2 (c - sigma)] < 0,
    linear in delta1 (the delta1 delta2 term is the a1 one); the two sets are intersected.
    """
    k = p.mu1 ** 2 * p.mu2
    out = Interval(0.0, math.inf, 'unbounded')
    for axis in (0, 1):
        t = _translation_terms(p, axis)
        out = _intersect(out, solve_affine(t.a0 + t.a1 * delta2,
                                           t.d * delta2 + k * (t.c - p.sigma_newton[axis])))
    return out


def largest_delta1(config: Config, delta2: float) -> Interval:
    """Largest delta1 (a supremum) satisfying (8), (9) at the given delta2."""
    return delta1_interval(theorem_inputs(config), delta2)


@dataclass(frozen=True)
class RegionReport:
    """Largest region (12) the configured gains support.

    delta2: solutions of (10); delta1_at_delta2_max: solutions of (8), (9) at delta2's
    supremum (None when delta2 is unbounded or empty); delta1_at_config_delta2: the same
    at the config's delta2; delta2_joint: the delta2 for which (8)-(10) together leave
    some delta1 > 0 (None where not derived, see notes). All ends are suprema.
    """

    delta2: Interval
    delta1_at_delta2_max: Interval | None
    delta1_at_config_delta2: Interval
    config_delta2: float
    delta2_joint: Interval | None
    notes: tuple

    def as_dict(self) -> dict:
        """JSON-ready mapping."""
        def opt(x):
            return None if x is None else x.as_dict()
        return {'delta2': self.delta2.as_dict(),
                'delta1_at_delta2_max': opt(self.delta1_at_delta2_max),
                'delta1_at_config_delta2': self.delta1_at_config_delta2.as_dict(),
                'config_delta2': self.config_delta2, 'delta2_joint': opt(self.delta2_joint),
                'notes': list(self.notes)}


def max_region(config: Config) -> RegionReport:
    """Largest delta2 from (10), then the largest delta1 from (8), (9) at that delta2.

    Closed forms: delta2 < mu2^2 (sigma3 - c3) / bb (when bb > 0), then
    delta1 < -(d delta2 + mu1^2 mu2 (c - sigma_i)) / (a0 + a1 delta2) for each of (8), (9).
    Since a1, d >= 0 a larger delta2 shrinks delta1, so the pair is one end of a
    trade-off; the delta1 at the config's delta2 and the joint delta2 limit (the delta2 at
    which the delta1 range of (8), (9) closes, -mu1^2 mu2 (c - sigma_i) / d, exact when
    a0 >= 0, which holds for v >= 1) are given too.
    """
    p = theorem_inputs(config)
    notes = []
    d2 = delta2_interval(p)
    at_max = None
    if d2.status == 'bounded':
        at_max = delta1_interval(p, d2.upper)
        if at_max.status == 'empty':
            notes.append(f'at delta2 -> {d2.upper:.4g} rad, (8)-(9) admit no delta1 > 0: '
                         f'its m_d (1 + v) delta2 terms exceed the margin sigma1, sigma2 leave')
    elif d2.status == 'unbounded':
        notes.append('(10) holds for every delta2 above its lower end: delta2 is unbounded')
    else:
        notes.append('(10) holds for no delta2 > 0: sigma3 is too small for any region')
    at_config = delta1_interval(p, p.delta2)
    joint = None
    k = p.mu1 ** 2 * p.mu2
    terms = [_translation_terms(p, axis) for axis in (0, 1)]
    if all(t.a0 >= 0.0 for t in terms):
        # a0, a1 >= 0: the delta1 range of (8)/(9) is non-empty iff its delta1 -> 0 limit
        # d delta2 + k (c - sigma) is < 0, an affine condition on delta2.
        joint = d2
        for axis, t in enumerate(terms):
            joint = _intersect(joint, solve_affine(t.d, k * (t.c - p.sigma_newton[axis])))
    else:
        notes.append('joint delta2 limit not derived: a coefficient of delta1 in (8)/(9) is '
                     'negative (v < 1)')
    return RegionReport(delta2=d2, delta1_at_delta2_max=at_max,
                        delta1_at_config_delta2=at_config, config_delta2=p.delta2,
                        delta2_joint=joint, notes=tuple(notes))


@dataclass(frozen=True)
class UncertaintyReport:
    """Largest uncertainty bounds the gains tolerate at the configured region.

    dm0: values [0, sup) for which (8) and (9) hold, capped by dm0 < m; dI0: the same for
    (10), capped by dI0 < I. ``*_limited_by`` names what sets the supremum.
    """

    dm0: Interval
    dm0_limited_by: str
    dI0: Interval
    dI0_limited_by: str

    def as_dict(self) -> dict:
        """JSON-ready mapping."""
        return {'dm0': self.dm0.as_dict(), 'dm0_limited_by': self.dm0_limited_by,
                'dI0': self.dI0.as_dict(), 'dI0_limited_by': self.dI0_limited_by}


def _from_zero(slope: float, lhs0: float) -> Interval:
    """{x >= 0 : lhs0 + slope x < 0} for slope > 0: [0, -lhs0/slope), empty if lhs0 >= 0."""
    return Interval(0.0, -lhs0 / slope, 'bounded') if lhs0 < 0.0 else EMPTY


def _cap(interval: Interval, cap: float, what: str, cap_name: str):
    if interval.status == 'empty':
        return interval, f'{what}: fails even with no uncertainty'
    if interval.upper >= cap:
        return Interval(interval.lower, cap, 'bounded'), cap_name
    return interval, what


def max_uncertainty(config: Config) -> UncertaintyReport:
    """Largest dm0 (from (8), (9)) and dI0 (from (10)) for the configured gains and region.

    By max(|a + b|, |a - b|) = |a| + b the LHS are affine and increasing in the bounds:
    lhs8(dm0) = lhs8(0) + [v mu2 (1 + v) delta1 + mu1^2 mu2 xi2] dm0 (eta2 for (9)) and
    lhs10(dI0) = lhs10(0) + [v (1 + v) delta2 + mu2^2 psi2] dI0, with positive slopes,
    so dm0 < -lhs(0) / slope. Capped by Section 2's dm0 < m, dI0 < I.
    """
    p = theorem_inputs(config)
    v, mu1, mu2, b = p.v, p.mu1, p.mu2, p.bounds
    nominal = dataclasses.replace(p, dm0=0.0, dI0=0.0)
    dm0 = Interval(0.0, math.inf, 'unbounded')
    for lhs0, own2 in ((lhs8_si(nominal), b.xi2), (lhs9_si(nominal), b.eta2)):
        # slope > 0 (delta1, v, mu2 > 0): the set is [0, -lhs0/slope) when lhs0 < 0.
        slope = v * mu2 * (1 + v) * p.delta1 + mu1 ** 2 * mu2 * own2
        dm0 = _intersect(dm0, _from_zero(slope, lhs0))
    dI0 = _from_zero(v * (1 + v) * p.delta2 + mu2 ** 2 * b.psi2, lhs10_si(nominal))
    dm0, dm0_by = _cap(dm0, p.m, '(8)-(9)', 'dm0 < m (Section 2)')
    dI0, dI0_by = _cap(dI0, p.inertia, '(10)', 'dI0 < I (Section 2)')
    return UncertaintyReport(dm0=dm0, dm0_limited_by=dm0_by, dI0=dI0, dI0_limited_by=dI0_by)
