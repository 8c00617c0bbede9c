"""ASAE S368.4's K and apparent modulus against published Hertz numbers.

References: ASAE S368.4 Table 1, K(cos theta = 0) = 1.3514; Timoshenko & Goodier (1951),
Theory of Elasticity, Hertz contact table of m and n (contact semi-axes), printed to 3
digits. That table was computed by hand: its entries scatter up to 0.26 % (at 65-75 deg)
about the exact elliptic-integral solution, hence the 0.3 % tolerance.

K at cos(theta) > 0 is checked without the module's elliptic integrals: the approach of an
elliptic Hertz contact is the Boussinesq integral of its pressure over the contact ellipse,
taken here by quadrature on Timoshenko's semi-axes; at a fixed load and curvature sum K is
proportional to that approach (the standard's equation), so K / K(0) is the approach over
a sphere's.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from demcal.errors import ConfigError
from demcal.materials import asae

# theta [deg], m, n as printed by Timoshenko & Goodier.
TIMOSHENKO = [
    (30, 2.731, 0.493), (35, 2.397, 0.530), (40, 2.136, 0.567), (45, 1.926, 0.604),
    (50, 1.754, 0.641), (55, 1.611, 0.678), (60, 1.486, 0.717), (65, 1.378, 0.759),
    (70, 1.284, 0.802), (75, 1.202, 0.846), (80, 1.128, 0.893), (85, 1.061, 0.944),
    (90, 1.000, 1.000),
]


@pytest.mark.parametrize(("theta", "m_ref", "n_ref"), TIMOSHENKO)
def test_elliptic_solution_reproduces_timoshenko_table(theta, m_ref, n_ref):
    m, n = asae.contact_semi_axes_coefficients(np.cos(np.radians(theta)))
    assert m == pytest.approx(m_ref, rel=3e-3)
    assert n == pytest.approx(n_ref, rel=3e-3)


def _approach_over_a_spheres(m, n):
    """delta / delta_sphere of a Hertz ellipse a = m c, b = n c (same load, E*, A + B).

    The two surfaces' displacement at the centre is (1 / (pi E*)) integral of p / r dA; with
    p = p0 sqrt(1 - rho^2 / rho_max(phi)^2) the radial integral is p0 pi rho_max / 4, so
    delta = p0 / (4 E*) integral rho_max dphi, p0 = 3 F / (2 pi a b) (Johnson 1985, 3.4)."""
    def rho_max(phi):
        return 1.0 / math.sqrt(math.cos(phi) ** 2 / m**2 + math.sin(phi) ** 2 / n**2)
    return quad(rho_max, 0.0, 2.0 * math.pi, epsabs=1e-13, epsrel=1e-12)[0] / (2 * math.pi
                                                                              * m * n)


def _table_band(m, n, rel=3e-3):
    """The quadrature's range over Timoshenko's m, n each within 0.3 % (their scatter)."""
    corners = [_approach_over_a_spheres(m * (1 + a * rel), n * (1 + b * rel))
               for a in (-1, 1) for b in (-1, 1)]
    return min(corners), max(corners)


def test_quadrature_of_a_sphere_is_hertz_sphere():
    assert _approach_over_a_spheres(1.0, 1.0) == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize(("theta", "m_ref", "n_ref"), TIMOSHENKO[:-1])
def test_k_above_zero_is_the_boussinesq_approach_on_timoshenkos_ellipse(theta, m_ref, n_ref):
    low, high = _table_band(m_ref, n_ref)
    k = float(asae.asae_k(math.cos(math.radians(theta)))) / 1.3514
    assert low <= k <= high


def test_k_at_a_spherical_contact_is_the_standards_value():
    assert asae.asae_k(0.0) == pytest.approx(1.3514, abs=5e-5)


def test_k_falls_monotonically_towards_a_cylinder_like_contact():
    k = asae.asae_k(np.linspace(0.0, 0.99, 34))
    assert np.all(np.diff(k) < 0)


# The standard's rounded constants against the exact sphere: E*(1 - nu^2) = C K^1.5 4 sqrt(2)
# / 3 (1 - nu^2) E* for a sphere on a plate gives C = 3 / (4 sqrt(2) K^1.5) = 0.33757.
ROUNDING = 0.338 * 1.3514**1.5 * 4 * math.sqrt(2) / 3


@pytest.mark.parametrize(("theta", "m_ref", "n_ref"), TIMOSHENKO[::3])
def test_apparent_modulus_recovers_the_modulus_of_a_hertz_compression(theta, m_ref, n_ref):
    """Synthesise F, D for a grain whose contacts have cos(theta) of a Timoshenko row: the
    approach by the Boussinesq quadrature on that row's ellipse, then apply the standard's
    equation. Within the table's 0.3 % band, raised to the power 1.5 of D in the equation."""
    e_true, nu = 80e6, 0.23
    c = math.cos(math.radians(theta))
    r1 = 5e-3
    r1p = r1 * (1 - c) / (1 + c)  # (1/R' - 1/R) / (1/R' + 1/R) = c
    a_plus_b = 0.5 * (1 / r1 + 1 / r1p)
    e_star = e_true / (1 - nu**2)  # grain on a rigid plate
    force = np.array([2.0, 8.0, 15.0])
    sphere = (9 * force**2 * a_plus_b / (16 * e_star**2)) ** (1 / 3)  # R_eff = 1 / (A + B)
    low, high = _table_band(m_ref, n_ref)
    # a larger approach reads as a softer grain
    e_low = asae.apparent_modulus(force, 2.0 * high * sphere, nu, r1, r1p)
    e_high = asae.apparent_modulus(force, 2.0 * low * sphere, nu, r1, r1p)
    assert np.all(e_low <= e_true * ROUNDING) and np.all(e_true * ROUNDING <= e_high)


def test_radii_of_curvature_by_the_sagitta_rule():
    r1, r1p = asae.radii_of_curvature(8.0, 6.0, 4.0)
    assert r1 == pytest.approx((16 + 4) / 4)
    assert r1p == pytest.approx((9 + 4) / 4)
    assert asae.cos_theta(r1, r1p) == pytest.approx((1 / r1p - 1 / r1) / (1 / r1p + 1 / r1))


@pytest.mark.parametrize("bad", [-0.1, 1.0, float("nan")])
def test_k_rejects_cos_theta_outside_its_domain(bad):
    with pytest.raises(ConfigError, match="cos_theta"):
        asae.asae_k(bad)


def test_apparent_modulus_rejects_bad_poisson_and_load():
    with pytest.raises(ConfigError, match="poisson_ratio"):
        asae.apparent_modulus(10.0, 3e-4, 0.7, 3.7e-3, 3.7e-3)
    with pytest.raises(ConfigError, match="force"):
        asae.apparent_modulus(-10.0, 3e-4, 0.3, 3.7e-3, 3.7e-3)
