"""A method defined outside dacorl/: a composition of existing pieces plus one new guard,
registered from here and run through the runner to a finished, valid run (docs/extending.md)."""

from __future__ import annotations

import json

import pytest
import torch
from golden_runs import compose

from dacorl import registry
from dacorl.methods import build
from dacorl.methods.guards import Guard
from dacorl.runner import run
from dacorl.tracking import read_run
from dacorl.tracking.check import check_run


class AnchorL2(Guard):
    """weight * ||theta - theta_start||^2: every parameter pulled to its period-start value."""

    name = "l2"

    def __init__(self, weight: float):
        self.weight = weight
        self.anchor: list[torch.Tensor] | None = None

    def start_period(self, layout, period):
        self.anchor = [p.detach().clone() for p in layout.policy.parameters()]

    def loss_fn(self, layout):
        def l2(obs):
            params = list(layout.policy.parameters())
            pen = sum(((p - a) ** 2).sum() for p, a in zip(params, self.anchor, strict=True))
            return self.weight * pen, {"loss_l2": pen.item()}

        return l2

    def state_dict(self):
        return {"anchor": self.anchor}

    def load_state_dict(self, state, layout):
        self.anchor = state["anchor"]


@pytest.fixture
def toy_registered(monkeypatch):
    monkeypatch.setitem(registry.GUARDS, "l2", "toy")
    monkeypatch.setitem(build.GUARD_BUILDERS, "l2", lambda cfg, rng: AnchorL2(0.5))
    entry = registry.MethodEntry("toy", "Toy", "#17becf", "crp", "expandable", ("l2",), paper=False)
    monkeypatch.setitem(registry.METHODS, "toy", entry)
    yield entry


def test_a_method_registered_from_outside_runs_to_a_valid_summary(tmp_path, toy_registered):
    cfg = compose(
        ("env=navigation_type1", "method=dacorl", "method.name=toy", "method.guards=[l2]")
    )
    out = tmp_path / "run"
    summary = run(cfg, out)
    assert summary["method"] == "toy" and json.loads((out / "summary.json").read_text())
    status, _ = check_run(out)
    assert status == 0
    topics, _ = read_run(out)
    later = [r for r in topics["/train"] if r["iteration"] > 1]
    assert later and all("loss_l2" in r for r in later)  # the new guard's term is in the loss
    assert any(r["loss_l2"] > 0 for r in later)
    assert "loss_distill" not in topics["/train"][-1]  # the guard list replaced distillation


def test_a_registered_name_pins_its_composition():
    from dacorl.config import ConfigError, validate

    cfg = compose(("env=navigation_type1", "method=dacorl", "method.guards=[]"))
    with pytest.raises(ConfigError, match="give it its own name"):
        validate(cfg)
    validate(compose(("env=navigation_type1", "method=dacorl_no_distill")))
