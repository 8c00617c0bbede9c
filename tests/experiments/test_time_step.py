"""A run that blows up at the default time step is run again at half of it: the retry is
the run a user would get by setting that step, and a step the user set is never changed."""

import pytest

from demcal.engine.simulation import UnstableSimulationError
from demcal.experiments import ContactParameters, DropTest

PARAMS = ContactParameters(wall_restitution=0.5)


class UnstableAbove(DropTest):
    """The drop test, made to blow up at its first step whenever the step exceeds
    ``limit`` [s] (the way a real run does when the step crosses its stability limit)."""

    limit = 0.0

    def _start(self, *args, **kwargs):
        run = super()._start(*args, **kwargs)
        if run.dt > self.limit:
            raise UnstableSimulationError(f"step 0: dt {run.dt:.3g} s above {self.limit:.3g} s")
        return run


def default_step() -> float:
    return DropTest().run(PARAMS).values["time_step_s"]


def test_a_stable_run_keeps_the_default_step():
    values = DropTest().run(PARAMS).values
    assert values["time_step_halvings"] == 0
    assert values["time_step_s"] > 0


@pytest.mark.parametrize("halvings", [1, 2])
def test_an_unstable_run_is_the_run_at_half_the_step(halvings):
    dt = default_step()
    test = UnstableAbove()
    test.limit = dt * 0.5 ** halvings * 1.01
    got = test.run(PARAMS)
    assert got.values["time_step_halvings"] == halvings
    assert got.values["time_step_s"] == pytest.approx(dt * 0.5 ** halvings, rel=1e-12)
    set_by_user = DropTest(time_step_s=dt * 0.5 ** halvings).run(PARAMS)
    for key in ("rebound_height_m", "restitution", "contact_steps"):
        assert got.values[key] == set_by_user.values[key]
    assert got.digest == DropTest().run(PARAMS).digest  # the run's key is its inputs
    assert test._step_fraction == 1.0  # the next run starts at the default again


def test_a_run_unstable_at_a_quarter_step_fails():
    test = UnstableAbove()
    test.limit = default_step() * 0.2
    with pytest.raises(UnstableSimulationError):
        test.run(PARAMS)
    assert test._step_fraction == 1.0


def test_a_step_set_in_the_config_is_never_changed():
    dt = default_step()
    test = UnstableAbove(time_step_s=dt)
    test.limit = 0.9 * dt
    with pytest.raises(UnstableSimulationError):
        test.run(PARAMS)
