"""The environment's reference cursors: read one instant at a time or tabulated ahead."""

import numpy as np

from bbmujoco.envs.references import fixed, random_steps
from bbmujoco.simulation.reference import Reference


def test_a_tabulated_random_reference_is_the_one_read_step_by_step():
    """Tabulating draws the same levels and holds as reading on, and gives the same values."""
    instants = np.arange(2000) * 0.01
    stepped = random_steps(np.random.default_rng(4), 1.0)
    tabulated = random_steps(np.random.default_rng(4), 1.0)
    by_step = [stepped.at(float(t)) for t in instants]
    table = tabulated.at_each(instants)
    assert table.tolist() == by_step
    assert len(set(by_step)) >= 4  # 20 s of 2-5 s holds: several levels
    assert tabulated.times == stepped.times and tabulated.values == stepped.values


def test_a_tabulated_schedule_switches_on_its_instants():
    schedule = Reference(times=(0.0, 0.3, 0.5), values=(0.2, 0.8, 0.4))
    table = fixed(schedule).at_each(np.arange(8) * 0.1)
    assert table.tolist() == [0.2, 0.2, 0.2, 0.8, 0.8, 0.4, 0.4, 0.4]
