"""Scenario files: inheritance with ``base``, one source per parameter, summaries."""

from __future__ import annotations

import pytest
import yaml

from bot_env.scenario import describe_scenario, load_scenario, read_scenario_dict
from bot_env.validation import ConfigError


def test_scenario4_is_scenario3_with_another_cost():
    s3, s4 = read_scenario_dict("scenario3"), read_scenario_dict("scenario4")
    differing = {k for k in set(s3) | set(s4) if s3.get(k) != s4.get(k)}
    assert differing == {"name", "description", "reference", "cost"}
    assert s4["cost"]["kind"] == "detect_and_hide"
    s1, s2 = read_scenario_dict("scenario1"), read_scenario_dict("scenario2")
    assert {k for k in set(s1) | set(s2) if s1.get(k) != s2.get(k)} == {
        "name",
        "description",
        "reference",
        "targets",
        "cost",
    }


def test_a_user_file_inherits_deep_merged(tmp_path):
    (tmp_path / "mine.yaml").write_text(
        yaml.safe_dump({"base": "scenario3", "name": "mine", "carrier": {"speed": 3.0}})
    )
    (tmp_path / "child.yaml").write_text(
        yaml.safe_dump({"base": "mine.yaml", "name": "child", "horizon_steps": 7})
    )
    sc = load_scenario(str(tmp_path / "child.yaml"))
    assert sc.name == "child" and sc.horizon_steps == 7
    assert sc.carrier.course.speed == 3.0  # from mine.yaml (relative to the child)
    assert sc.carrier.course.heading_deg == 90.0  # deep merge: scenario3's other keys stay
    assert "base" not in sc.spec


def test_bad_bases_are_clear_errors(tmp_path):
    (tmp_path / "a.yaml").write_text(yaml.safe_dump({"base": "b.yaml", "name": "a"}))
    (tmp_path / "b.yaml").write_text(yaml.safe_dump({"base": "a.yaml", "name": "b"}))
    with pytest.raises(ConfigError, match=r"base: got .*a.yaml -> b.yaml -> a.yaml"):
        load_scenario(str(tmp_path / "a.yaml"))
    (tmp_path / "c.yaml").write_text(yaml.safe_dump({"base": "nowhere", "name": "c"}))
    with pytest.raises(ConfigError, match=r"scenario: got 'nowhere'"):
        load_scenario(str(tmp_path / "c.yaml"))
    with pytest.raises(ConfigError, match=r"base: got 3"):
        load_scenario({"base": 3})


def test_summary_names_the_key_numbers():
    text = describe_scenario(load_scenario("scenario3"))
    assert "45 moves" in text and "TMA (UKF)" in text and "from the target models" in text
    assert "known" in describe_scenario(load_scenario("scenario1"))


def test_a_file_named_like_its_shipped_base_is_not_a_cycle(tmp_path):
    (tmp_path / "scenario3.yaml").write_text(
        yaml.safe_dump({"base": "scenario3", "name": "my3", "horizon_steps": 4})
    )
    sc = load_scenario(str(tmp_path / "scenario3.yaml"))
    assert sc.name == "my3" and sc.horizon_steps == 4
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "c.yaml").write_text(yaml.safe_dump({"base": "../scenario3", "name": "c"}))
    assert load_scenario(str(tmp_path / "sub" / "c.yaml")).horizon_steps == 4  # .yaml optional


def test_env_id_lists():
    from bot_env.registration import SCENARIO_IDS, check_env_ids

    assert check_env_ids("all") == sorted(SCENARIO_IDS)
    assert check_env_ids(["bot_env/Scenario2-v0"]) == ["bot_env/Scenario2-v0"]
    with pytest.raises(ConfigError, match="'all' alone"):
        check_env_ids(["all", "bot_env/Scenario9-v0"])
    with pytest.raises(ConfigError, match="repeated"):
        check_env_ids(["bot_env/Scenario2-v0", "bot_env/Scenario2-v0"])
    with pytest.raises(ConfigError, match="Scenario9"):
        check_env_ids(["bot_env/Scenario9-v0"])


def test_numpy_overrides_are_stored_as_plain_values(tmp_path):
    import numpy as np

    from bot_env.scenario import load_scenario as load

    sc = load("scenario1", {"horizon_steps": np.int64(5), "carrier": {"speed": np.float64(4.0)}})
    assert type(sc.spec["horizon_steps"]) is int and type(sc.spec["carrier"]["speed"]) is float
