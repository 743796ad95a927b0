"""A battery's blind collision run over the real services gives the detector study its run."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from tankguard.analysis.battery.detector_study import first_alarm, read_signals
from tankguard.control.energy_budget import save_budget
from tankguard.protocol.toml_config import dump_toml
from tankguard.protocol.transport import free_loopback_endpoint
from tankguard.sim_robot.config import SimConfig
from tankguard.workflows.battery_services import run_over_services
from tankguard.workflows.errors import WorkflowConfigError
from tests.support.plans import OptimisedPlan
from tests.support.runs import chest_collision

_AFTER_ARRIVAL_S = 1.0


@pytest.mark.slow
def test_a_blind_chest_collision_over_the_services_has_its_onset_and_signals(
    tmp_path: Path, optimised_plan: OptimisedPlan
) -> None:
    chest = chest_collision(optimised_plan.path, tmp_path)
    model, task, scenario, sim = chest.model, chest.task, chest.scenario, chest.config
    budget = tmp_path / "budget.npz"
    save_budget(chest.budget, budget)
    assert sim.human is not None
    # What the robot-server reads: the scenario's sim through TOML text, unchanged.
    text = dump_toml({"sim": sim.to_mapping()})
    assert SimConfig.from_mapping(tomllib.loads(text)["sim"]) == sim
    arrive = scenario.arrive_s(task)
    assert arrive is not None
    output = tmp_path / "chest.blind.mcap"
    run_over_services(
        sim,
        "monitor",
        plan=optimised_plan.path,
        budget=budget,
        ticks=round((arrive + _AFTER_ARRIVAL_S) * 1000),
        output=output,
        endpoint=free_loopback_endpoint(),
    )
    run = read_signals(output, model)
    assert run.onset_ns is not None
    assert run.onset_ns < arrive * 1e9 + 0.1e9  # the TCP meets the chest about when planned
    assert run.body.contact_force.max() > 10.0
    assert run.body.compression.max() > 0.0  # the chest's spring pressed
    ticks = run.time_ns.size
    for name in ("tank", "builtin", "observer"):
        assert run.signals[name].shape[0] == ticks, name
        assert np.isfinite(run.signals[name]).all(), name
    tank = first_alarm(run, "tank", np.zeros(7))
    assert tank is not None
    assert tank >= run.onset_ns
    # The monitoring controller's own detection (its SafetyEvent) is the offline tank alarm.
    assert run.detected_ns == tank
    assert run.compliant_ns is None  # blind: nothing reacts


def test_a_law_that_is_not_the_batterys_is_refused_by_name(tmp_path: Path) -> None:
    with pytest.raises(WorkflowConfigError, match=r"battery law 'plan': valid are \['monitor'"):
        run_over_services(
            SimConfig(), "plan", plan=tmp_path / "p.npz", budget=None, ticks=10, output=tmp_path
        )
