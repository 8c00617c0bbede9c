"""Small engine set-ups shared by the engine tests (SN29 spheres on acrylic)."""

import numpy as np

from demcal.contact.hertz_mindlin import HertzMindlin
from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from demcal.geometry.walls import Plane
from demcal.materials import Interaction, load_material

SOY = load_material("soybean_sn29")
ACRYLIC = load_material("acrylic")
RADIUS = 0.5 * SOY.particle.diameter


# Hertz's results as textbooks print them (Johnson 1985, Contact Mechanics, Eq. 4.22-4.23
# and 11.24), written here from the materials' E and nu, not taken from the engine.
def hertz_e_star(a, b) -> float:
    """1 / E* = (1 - nu_a^2) / E_a + (1 - nu_b^2) / E_b."""
    return 1.0 / ((1 - a.poisson_ratio**2) / a.youngs_modulus
                  + (1 - b.poisson_ratio**2) / b.youngs_modulus)


def mindlin_g_star(a, b) -> float:
    """Mindlin's effective shear modulus: 1 / G* = (2 - nu_a)/G_a + (2 - nu_b)/G_b,
    G = E / (2 (1 + nu)) (Mindlin & Deresiewicz 1953)."""
    def term(m):
        return (2 - m.poisson_ratio) * 2 * (1 + m.poisson_ratio) / m.youngs_modulus
    return 1.0 / (term(a) + term(b))


def hertz_impact_time(m_eff, r_eff, e_star, speed) -> float:
    """The duration of an elastic impact at ``speed``: 2.868 (m*^2 / (R* E*^2 v))^(1/5)."""
    return 2.868 * (m_eff**2 / (r_eff * e_star**2 * speed)) ** 0.2


def model(e=0.5, mu_s=0.0, mu_r=0.0, e_pp=None, mu_s_pp=None, mu_r_pp=None, rolling="standard"):
    wall = Interaction(materials=("soybean_sn29", "acrylic"), restitution=e,
                       static_friction=mu_s, rolling_friction=mu_r)
    pp = Interaction(materials=("soybean_sn29", "soybean_sn29"),
                     restitution=e if e_pp is None else e_pp,
                     static_friction=mu_s if mu_s_pp is None else mu_s_pp,
                     rolling_friction=mu_r if mu_r_pp is None else mu_r_pp)
    return HertzMindlin((SOY, ACRYLIC), (wall, pp), rolling=rolling)


def floor():
    return Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), "acrylic")


def wall_impact(e, speed=2.2, dt=2e-6, gap=1e-5):
    """One sphere ``gap`` above the floor, hitting it head-on without gravity."""
    state = ParticleState.spheres([[0, 0, RADIUS + gap]], RADIUS, SOY.density,
                                  velocity=[[0, 0, -speed]])
    sim = Simulation(model(e), state, [floor()], gravity=(0, 0, 0), dt=dt)
    return sim


def pair_impact(e, speed=1.0, dt=2e-6):
    """Two spheres meeting head-on along x, each at ``speed`` [m/s]; no gravity."""
    gap = 1e-5
    pos = [[-RADIUS - gap, 0, 0], [RADIUS + gap, 0, 0]]
    state = ParticleState.spheres(pos, RADIUS, SOY.density,
                                  velocity=[[speed, 0, 0], [-speed, 0, 0]])
    return Simulation(model(e_pp=e), state, [], gravity=(0, 0, 0), dt=dt)


def random_cluster(side=4, seed=1):
    """side^3 spheres on a jittered lattice, many in shallow contact, random motion."""
    rng = np.random.default_rng(seed)
    grid = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    n = grid.shape[0]
    pos = (grid * 2.0 + 1.1) * RADIUS + rng.uniform(-0.01, 0.01, (n, 3)) * RADIUS
    radius = RADIUS * rng.uniform(0.97, 1.03, n)
    return ParticleState.spheres(pos, radius, SOY.density,
                                 velocity=rng.normal(0, 0.05, (n, 3)),
                                 angular_velocity=rng.normal(0, 5, (n, 3)))


def run_counting_rebuilds(sim, steps):
    """Run ``steps`` steps one at a time; how many list rebuilds they made (a rebuild writes
    the spare pair and wall books, which then become the books: their arrays change)."""
    def books():
        return sim._pairs.book.nbr.ctypes.data, sim._wall_books.book.elem.ctypes.data

    count = 0
    for _ in range(steps):
        before = books()
        sim.run(1)
        count += books() != before
    return count
