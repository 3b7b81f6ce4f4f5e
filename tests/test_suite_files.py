"""Scenario and suite files (agents/benchmark/suites.py): loading shipped and user files with their error messages,
the time spans and the held-out rule on hand-made scenarios, the summary line, and the policy checks.

Scenario spans are checked against Julian dates computed by hand (2024-03-21T00:00 UTC = JD 2460390.5).
"""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml

from agents.benchmark import suites
from agents.benchmark.suites import (DEFAULT_JOB_COST_S, JOB_COST_S, NAME_RE, POLICY_KEYS, SUITE_NAMES, Scenario,
                                     Suite, check_policy_names, differences, held_out_from, left_out_by_default,
                                     load_scenario, load_suite, load_suites, looks_like_file, named_scenarios,
                                     off_scenario, scenario_names, spacecraft_label, suite_names)
from geosk_env.config import GeoSKConfig


def _scen(name, epoch="2024-03-21T00:00:00", days=10.0, rng=0.0, lon=143.0, sc="next-ets", shipped=False):
    cfg = GeoSKConfig(epoch=epoch, episode_days=days, epoch_range_days=rng, station_lon_deg=lon, spacecraft=sc)
    return Scenario(name, Path(f"{name}.yaml"), cfg, shipped)


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_span_days_and_evaluation_config():
    s = _scen("a", days=10.0, rng=5.0)
    assert s.days == 10.0
    assert s.span_jd() == (2460390.5, 2460390.5 + 15.0)
    ev = s.evaluation_config()
    assert ev.episode_days == 10.0 and ev.epoch_range_days == 0.0 and ev.terminate_on_exit is False
    assert ev.epoch == s.config.epoch
    noon = _scen("b", epoch="2024-03-21T12:00:00", days=1.0)
    assert noon.span_jd() == (2460391.0, 2460392.0)


def test_summary_and_spacecraft_label():
    assert _scen("a", lon=143.0, days=10.0).summary() == "143°E, next-ets, from 2024-03-21T00:00:00, 10 days"
    assert _scen("w", lon=-115.5, days=365.0, rng=2.0).summary(3.0) == (
        "115.5°W, next-ets, from 2024-03-21T00:00:00 (+2 d range when trained on), 3 days")
    assert _scen("z", lon=0.0).summary().startswith("0°E, ")
    custom = dict(mass_kg=2000.0, thrust_n=0.1, isp_s=1600.0, area_m2=50.0, cr=1.2, propellant_kg=300.0)
    c = GeoSKConfig(spacecraft=custom, epoch="2024-03-21T00:00:00", episode_days=365.0)
    assert spacecraft_label(c) == "custom (2000 kg, 0.1 N, Isp 1600 s)"
    assert spacecraft_label(GeoSKConfig(spacecraft="eutelsat-115wb")) == "eutelsat-115wb"
    s = Scenario("c", Path("c.yaml"), c, False)
    assert s.summary() == "143°E, custom (2000 kg, 0.1 N, Isp 1600 s), from 2024-03-21T00:00:00, 365 days"


def test_differences_and_the_held_out_rule():
    a = _scen("a", epoch="2024-03-21T00:00:00", days=10.0)
    touching = _scen("b", epoch="2024-03-31T00:00:00", days=10.0)   # starts where a ends: disjoint
    overlapping = _scen("c", epoch="2024-03-30T23:00:00", days=10.0)
    assert differences(a, touching) == ["time"] and differences(touching, a) == ["time"]
    assert differences(a, overlapping) == [] and differences(overlapping, a) == []
    assert differences(a, _scen("d", lon=143.0 + 2e-9)) == ["longitude"]
    assert differences(a, _scen("d", lon=143.0 + 5e-10)) == []
    assert differences(a, _scen("e", sc="eutelsat-115wb", epoch="2025-01-01T00:00:00")) == ["time", "spacecraft"]
    train = Suite("train", "", (a, _scen("t2", epoch="2024-06-01T00:00:00", lon=75.0)))
    val = Suite("validation", "", (_scen("v", epoch="2025-01-01T00:00:00", lon=10.0, sc="eutelsat-115wb"),))
    good = Suite("test", "", (_scen("g1", epoch="2026-01-01T00:00:00", lon=143.0),
                              _scen("g2", epoch="2027-01-01T00:00:00", lon=-30.0, sc="eutelsat-115wb")))
    assert held_out_from(good, [train, val]) == []
    # a test scenario overlapping a validation one; no new longitude (75 and 143 are train's); validation's
    # spacecraft does not count (only train's)
    bad = Suite("test", "", (_scen("b1", epoch="2025-01-05T00:00:00", lon=75.0, sc="eutelsat-115wb"),
                             _scen("b2", epoch="2026-01-01T00:00:00", lon=143.0)))
    assert held_out_from(bad, [train, val]) == ["b1 overlaps v in time",
                                               "no test scenario has a longitude that no train scenario has"]
    same = Suite("mine", "", (_scen("s1", epoch="2030-01-01T00:00:00", lon=143.0),))
    assert held_out_from(same, [train]) == ["no mine scenario has a longitude that no train scenario has",
                                            "no mine scenario has a spacecraft that no train scenario has"]
    assert held_out_from(same, [val]) == []   # no train suite among the others: nothing seen


def test_shipped_suites_and_scenarios():
    names = suite_names()
    assert names[:3] == list(SUITE_NAMES) and "left_out_by_default" not in names
    assert scenario_names() == sorted(scenario_names()) and "train-143e-2024" in scenario_names()
    test = load_suite("test")
    assert test.shipped and test.source == "suites.yaml" and len(test.names) == 6
    assert test.names[0] == "test-143e-2027" and "  " not in test.description and test.description
    assert held_out_from(test, [load_suite("train"), load_suite("validation")]) == []
    s = load_scenario("train-143e-2024")
    assert s.shipped and s.name == "train-143e-2024" and s.path.name == "train-143e-2024.yaml"
    assert set(load_suites()) == set(names)
    lo = left_out_by_default()
    assert "tpm-case2" in lo and all("\n" not in v and "  " not in v for v in lo.values())
    with pytest.raises(ValueError, match=r"^unknown scenario 'nope'; valid: ops-test-105w-2028-spt100-failure, .* \(or a scenario "
                                         r"file, path/to/scenario.yaml\)$"):
        load_scenario("nope")
    with pytest.raises(ValueError, match=r"^unknown scenario 'Train-143e-2024'"):
        load_scenario("Train-143e-2024")
    with pytest.raises(ValueError, match=r"^unknown suite 'nope'; valid: train, validation, test, .*\(or a suite file, "
                                         r"path/to/suite.yaml\)$|^unknown suite 'nope'; valid: train, validation, test "
                                         r"\(or a suite file"):
        load_suite("nope")
    assert NAME_RE.match("a-1") and not NAME_RE.match("-a") and not NAME_RE.match("a_b")


def test_user_files(tmp_path, monkeypatch):
    assert looks_like_file("x.yaml") and looks_like_file("x.yml") and looks_like_file("d/x")
    assert looks_like_file("d\\x") and not looks_like_file("train-143e-2024")
    sc = _write(tmp_path / "mine.yaml", "episode_days: 4\nstation_lon_deg: 10.0\n")
    s = load_scenario(str(sc))
    assert s.name == "mine" and not s.shipped and s.config.episode_days == 4.0 and s.path == sc
    assert load_scenario(sc).name == "mine"                       # a Path is a file
    assert load_scenario("mine.yaml", relative_to=tmp_path).path == tmp_path / "mine.yaml"
    assert load_scenario(str(sc), relative_to=Path("/nonexistent")).path == sc   # absolute: not re-rooted
    with pytest.raises(FileNotFoundError, match=r"^scenario file not found: .*gone.yaml$"):
        load_scenario(str(tmp_path / "gone.yaml"))
    (tmp_path / "sub").mkdir()
    _write(tmp_path / "sub" / "other.yaml", "episode_days: 2\n")
    suite = _write(tmp_path / "suite.yaml", "mine:\n  description: >-\n    two   words\n"
                                           "  scenarios: [mine.yaml, sub/other.yaml, train-143e-2024]\n")
    u = load_suite(str(suite))
    assert u.name == "mine" and u.description == "two words" and u.names == ["mine", "other", "train-143e-2024"]
    assert u.source == str(suite) and not u.shipped
    assert load_suite(suite).names == u.names
    multi = _write(tmp_path / "multi.yaml", "a:\n  scenarios: [mine.yaml]\nb:\n  scenarios: [sub/other.yaml]\n"
                                           "left_out_by_default:\n  x: y\n")
    assert load_suite(f"{multi}:b").names == ["other"] and load_suite(f"{multi}:b").description == ""
    monkeypatch.chdir(tmp_path)
    assert load_suite("multi.yaml:a").names == ["mine"]           # FILE:NAME without a folder in it
    with pytest.raises(ValueError, match=r"holds several suites \(a, b\): give .*multi.yaml:NAME$"):
        load_suite(str(multi))
    with pytest.raises(ValueError, match=r"multi.yaml: no suite 'c'; it has a, b$"):
        load_suite(f"{multi}:c")
    empty = _write(tmp_path / "empty.yaml", "left_out_by_default:\n  x: y\n")
    with pytest.raises(ValueError, match=r"empty.yaml: no suite in the file$"):
        load_suite(str(empty))
    with pytest.raises(FileNotFoundError, match=r"^suite file not found: .*none.yaml$"):
        load_suite(str(tmp_path / "none.yaml"))
    broken = _write(tmp_path / "broken.yaml", "a: [1,\n")
    try:
        yaml.safe_load(broken.read_text())
    except yaml.YAMLError as exc:
        why = " ".join(str(exc).split())
    with pytest.raises(ValueError) as err:
        load_suite(str(broken))
    assert str(err.value) == f"{broken}: not valid YAML: {why}" and "  " not in why and len(why) > 20
    listy = _write(tmp_path / "listy.yaml", "- a\n- b\n")
    with pytest.raises(ValueError, match=r"listy.yaml: must map suite names to \{description, scenarios\}, got list$"):
        load_suite(str(listy))
    blank = _write(tmp_path / "blank.yaml", "")
    with pytest.raises(ValueError, match=r"blank.yaml: no suite in the file$"):
        load_suite(str(blank))


@pytest.mark.parametrize("entry, msg", [
    ("[a]", r"suite 's' must be a mapping with keys 'scenarios' \(a list of names\), 'description' and optionally "
            r"'policies' \(its default policy set\)$"),
    ("{scenarios: [mine.yaml], policies: mpc}", r"suite 's': 'policies' must be a list of policy names, got 'mpc'$"),
    ("{description: d}", r"must be a mapping with keys 'scenarios'"),
    ("{scenarios: [mine.yaml], extra: 1}", r"must be a mapping with keys 'scenarios'"),
    ("{scenarios: []}", r"suite 's': 'scenarios' must be a non-empty list of scenario names, got \[\]$"),
    ("{scenarios: mine.yaml}", r"'scenarios' must be a non-empty list of scenario names, got 'mine.yaml'$"),
    ("{scenarios: [1]}", r"'scenarios' must be a non-empty list of scenario names, got \[1\]$"),
    ("{scenarios: [mine.yaml, mine.yaml]}", r"suite 's': scenario\(s\) listed twice: \['mine.yaml'\]$"),
    ("{scenarios: [mine.yaml, sub/mine.yaml]}", r"suite 's': two scenarios share the name\(s\) \['mine'\] \(the "
                                                r"output folders would collide\)$"),
    ("{scenarios: [gone.yaml]}", r"suite 's': scenario file not found: .*gone.yaml$"),
    ("{scenarios: [nope]}", r"suite 's': unknown scenario 'nope'"),
])
def test_suite_entry_errors(tmp_path, entry, msg):
    _write(tmp_path / "mine.yaml", "episode_days: 4\n")
    (tmp_path / "sub").mkdir()
    _write(tmp_path / "sub" / "mine.yaml", "episode_days: 3\n")
    f = _write(tmp_path / "s.yaml", f"s: {entry}\n")
    with pytest.raises(ValueError, match=msg):
        load_suite(str(f))


def test_named_scenarios(tmp_path):
    s = named_scenarios(["train-143e-2024", "val-143e-2025"])
    assert s.name == "scenarios" and s.description == "named scenarios" and s.source == "" and not s.shipped
    assert s.names == ["train-143e-2024", "val-143e-2025"]
    with pytest.raises(ValueError, match=r"^scenario\(s\) given twice: \['val-143e-2025'\]$"):
        named_scenarios(["val-143e-2025", "val-143e-2025"])
    with pytest.raises(ValueError, match=r"^no scenario given; valid: ops-test-105w-2028-spt100-failure, .*, test-105w-2028-spt100, "):
        named_scenarios([])
    (tmp_path / "a").mkdir()
    _write(tmp_path / "a" / "train-143e-2024.yaml", "episode_days: 2\n")
    with pytest.raises(ValueError, match=r"^two scenarios share the name\(s\) \['train-143e-2024'\] \(the output "
                                         r"folders would collide\); rename a file$"):
        named_scenarios(["train-143e-2024", str(tmp_path / "a" / "train-143e-2024.yaml")])
    assert named_scenarios([tmp_path / "a" / "train-143e-2024.yaml"]).names == ["train-143e-2024"]


def test_left_out_by_default_must_map_names_to_reasons(tmp_path, monkeypatch):
    (tmp_path / "suites.yaml").write_text("left_out_by_default: [a, b]\n")
    monkeypatch.setattr(suites, "configs_dir", lambda: tmp_path)
    with pytest.raises(ValueError, match=r"^suites.yaml: left_out_by_default must map policy names to reasons$"):
        left_out_by_default()
    (tmp_path / "suites.yaml").write_text("left_out_by_default:\n  a: 3\n")
    with pytest.raises(ValueError, match="must map policy names to reasons"):
        left_out_by_default()
    (tmp_path / "suites.yaml").write_text("x:\n  scenarios: [train-143e-2024]\n")
    assert left_out_by_default() == {} and suite_names() == ["x"]
    (tmp_path / "suites.yaml").write_text("left_out_by_default:\n  7: \"a\n    b\"\n")
    assert left_out_by_default() == {"7": "a b"} and suite_names() == []


def test_policy_checks(monkeypatch):
    check_policy_names(["none", "lqr+nav", "mpc"])
    with pytest.raises(ValueError, match=r"policy name\(s\) given more than once: \['none'\]"):
        check_policy_names(["none", "none"])
    with pytest.raises(ValueError, match=r"unknown policy 'no-such-policy'"):
        check_policy_names(["no-such-policy"])
    with pytest.raises(ValueError, match=r"'\+nav' puts a classical baseline behind the navigation filter; "
                                         r"'none\+nav' is not one"):
        check_policy_names(["none+nav+nav"])
    with pytest.raises(ValueError, match=r"unknown policy 'runs'"):
        check_policy_names(["runs"])
    check_policy_names(["mypkg.policies:Thing"])   # user policies are checked per scenario, not here
    cfg = GeoSKConfig(episode_days=10.0)
    assert off_scenario("none", cfg) is None

    class _Pulse:
        policy_env = {"action_mode": "pulse", "action_frame": "EME2000"}

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return obs[..., :3] * 0.0, state

    assert off_scenario(_Pulse(), cfg) is None                     # the policy's own keys only

    class _Bad(_Pulse):
        policy_env = {"control_interval_s": 600.0}

    assert "a policy may set only" in off_scenario(_Bad(), cfg)
    # the probe is two control intervals long
    seen = {}

    def fake(ref, probe):
        seen["days"] = probe.episode_days
        flown = probe.with_overrides(station_lon_deg=10.5, action_mode="pulse",
                                     window=dict(lon_halfwidth_deg=0.2))
        return SimpleNamespace(env_config=flown)

    monkeypatch.setattr(suites, "resolve_policy", fake)
    why = off_scenario("none", cfg)
    assert seen["days"] == pytest.approx(2 * 1800.0 / 86400.0, rel=1e-15)
    assert why.startswith("it fixes ") and "station_lon_deg=10.5 (scenario: 143)" in why
    assert "window={lon_halfwidth_deg: 0.2, " in why and "(scenario: {lon_halfwidth_deg: 0.1, " in why
    assert "action_mode" not in why
    assert POLICY_KEYS == ("action_mode", "action_frame")
    assert suites._short(True) == "True" and suites._short(0.5) == "0.5" and suites._short({"a": 2, "b": 1.5}) == (
        "{a: 2, b: 1.5}")
    assert JOB_COST_S["mpc"] > JOB_COST_S["lqr"] and DEFAULT_JOB_COST_S == 8.0
