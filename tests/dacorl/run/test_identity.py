"""A run's identity: which config differences refuse a resume."""

from dacorl.identity import ADDED_KEYS, differences


def test_a_key_added_later_matches_its_default_only():
    old = {"seed": 0, "context": {"alpha": 0.5, "sigma": 0.25}}  # recorded before the key
    same = {"seed": 0, "context": {"alpha": 0.5, "sigma": 0.25, "features": "mean"}}
    changed = {"seed": 0, "context": {"alpha": 0.5, "sigma": 0.25, "features": "standardized"}}
    assert ADDED_KEYS["context.features"] == "mean"
    assert differences(old, same) == []
    assert differences(old, changed) == ["context.features: 'mean' -> 'standardized'"]


def test_any_other_difference_is_named():
    a = {"seed": 0, "context": {"sigma": 0.25}}
    b = {"seed": 1, "context": {"sigma": 0.25, "extra": 3}}
    assert differences(a, b) == ["context.extra: '(absent)' -> 3", "seed: 0 -> 1"]
    assert differences(a, a) == []
