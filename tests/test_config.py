"""Configuration: every parameter dataclass refuses nonsense in its constructor, as a TOML file would."""

from __future__ import annotations

import dataclasses

import pytest

from dmptamp.config import (
    Config,
    ConfigError,
    DMPConfig,
    GroundingConfig,
    PI2Config,
    PolicyConfig,
    ShapingConfig,
    from_dict,
)
from dmptamp.errors import InputError
from dmptamp.world.hands import GripperGeometry
from dmptamp.world.jaw_hand import PandaGeometry
from dmptamp.world.observation import SuccessCriteria


@pytest.mark.parametrize("make, message", [
    (lambda: DMPConfig(n_steps=-1), "[dmp] n_steps must be > 0, got -1"),
    (lambda: DMPConfig(n_basis=1), "[dmp] n_basis must be at least 2"),
    (lambda: DMPConfig(alpha=float("nan")), "[dmp] alpha must be finite"),
    (lambda: DMPConfig(n_steps=2.5), "[dmp] n_steps must be an integer"),
    (lambda: DMPConfig(n_steps=9), "[dmp] n_steps must be at least n_basis (10), got 9"),   # rank A = min(T, N)
    (lambda: DMPConfig(n_steps=20, n_basis=21), "[dmp] n_steps must be at least n_basis (21), got 20"),
    (lambda: PI2Config(n_samples=1), "[pi2] n_samples must be at least 2"),
    (lambda: PI2Config(noise=True), "[pi2] noise must be a number"),
    (lambda: ShapingConfig(n_borders=10**6), "[shaping] n_borders must be at most 1,000"),
    (lambda: PolicyConfig(hidden=0), "[policy] hidden must be > 0"),
    (lambda: GroundingConfig(margin=-0.1), "[grounding] margin must be >= 0"),
])
def test_constructors_refuse_what_a_file_would(make, message):
    with pytest.raises(ConfigError) as err:
        make()
    assert str(err.value).startswith(message)


def test_a_file_and_a_constructor_give_the_same_message():
    with pytest.raises(ConfigError) as from_file:
        from_dict({"dmp": {"n_steps": -1}})
    with pytest.raises(ConfigError) as direct:
        DMPConfig(n_steps=-1)
    assert str(from_file.value) == str(direct.value)


def test_integers_given_for_floats_become_floats_and_replace_checks_too():
    assert DMPConfig(duration=15).duration == 15.0 and isinstance(DMPConfig(duration=15).duration, float)
    with pytest.raises(ConfigError):
        dataclasses.replace(Config().shaping, rc_star=0)
    with pytest.raises(ConfigError, match="unknown key 'rc_sta' in \\[shaping\\]"):
        from_dict({"shaping": {"rc_sta": 1.2}})


@pytest.mark.parametrize("make, fragment", [
    (lambda: SuccessCriteria(cell_width=0), "positive, finite"),
    (lambda: SuccessCriteria(max_tilt_deg=90), "below 90°"),
    (lambda: GripperGeometry(open_gap=-0.08), "positive and finite"),
    (lambda: GripperGeometry(finger_reach=0.2), "less than the finger length"),
    (lambda: PandaGeometry(tcp_offset=0.0), "positive distance"),
])
def test_world_parameters_are_checked_on_construction(make, fragment):
    with pytest.raises(InputError, match=fragment):
        make()
