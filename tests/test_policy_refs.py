"""Policy references (agents/benchmark/policyref.py): what each kind of input becomes, importing user code from a
module or a file (with the messages for what is missing), factories with and without an argument, policy_env
declarations, pickling, and the source file's checksum."""
from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import pytest

from agents.benchmark.policyref import (KINDS, PolicyRef, call_factory, check_is_policy, check_picklable,
                                        declared_policy_env, file_sha256, import_target, is_import_ref, policy_ref)
from geosk_env.config import GeoSKConfig


class _Pol:
    policy_env = {"action_mode": "pulse"}

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return obs, state


def _factory(cfg):
    return _Pol()


def test_kinds_and_names():
    assert KINDS == ("name", "import", "object")
    assert policy_ref("mpc") == PolicyRef("mpc", "name", "mpc")
    assert policy_ref("mpc", name="m") == PolicyRef("m", "name", "mpc")
    assert policy_ref("pkg.mod:Cls") == PolicyRef("pkg.mod:Cls", "import", "pkg.mod:Cls")
    assert policy_ref("d/f.py:Cls.attr").kind == "import"
    assert policy_ref(Path("runs/a")) == PolicyRef("runs/a", "name", "runs/a")
    assert policy_ref(Path("model.zip")) == PolicyRef("model.zip", "name", "./model.zip")
    p = _Pol()
    assert policy_ref(p) == PolicyRef("_Pol", "object", p)
    assert policy_ref(_Pol).name == "_Pol" and policy_ref(_Pol).kind == "object"     # a class is a factory
    assert policy_ref(_factory, name="f") == PolicyRef("f", "object", _factory)
    r = policy_ref("x")
    assert policy_ref(r) is r and policy_ref(r, "y") == PolicyRef("y", "name", "x")
    with pytest.raises(ValueError, match=r"^a policy name must be a non-empty string, got ''$"):
        policy_ref("  ")
    with pytest.raises(ValueError, match=r"^not a policy: 3 \(give a name, a run folder, 'module:Class', 'file.py:Class', "
                                         r"an object with predict\(obs\), or a factory GeoSKConfig -> policy\)$"):
        policy_ref(3)

    class _Callable:  # a callable without __name__: named by its type
        def __call__(self, cfg):
            return _Pol()

    c = _Callable()
    assert policy_ref(c) == PolicyRef("_Callable", "object", c)

    class _NotCallablePredict:
        predict = 5

    with pytest.raises(ValueError, match="not a policy"):
        policy_ref(_NotCallablePredict())
    with pytest.raises(ValueError, match=r"^unknown policy reference kind 'file'; valid: \('name', 'import', 'object'\)$"):
        PolicyRef("a", "file", "x")
    for bad in ("", "  ", 3):
        with pytest.raises(ValueError, match=r"^a policy needs a non-empty name, got "):
            PolicyRef(bad, "name", "x")
    assert is_import_ref("a.b:C") and is_import_ref("x/y.py:C") and not is_import_ref("runs/a")
    assert not is_import_ref("a:1") and not is_import_ref(3) and not is_import_ref("C:\\runs")


def test_sources():
    assert PolicyRef("a", "import", "m:C").source == "m:C"
    assert PolicyRef("a", "name", "runs/x").source == "runs/x"
    assert PolicyRef("a", "object", _Pol()).source == f"python object {__name__}._Pol"
    assert PolicyRef("a", "object", _Pol).source == f"python object {__name__}._Pol"
    assert PolicyRef("a", "object", _factory).source == f"python object {__name__}._factory"


def test_import_from_a_module_and_a_file(tmp_path, monkeypatch):
    obj, path = import_target("agents.benchmark.policyref:PolicyRef")
    assert obj is PolicyRef and path.name == "policyref.py"
    obj, path = import_target("agents.benchmark.policyref:PolicyRef.source")
    assert obj is PolicyRef.source
    obj, path = import_target("sys:maxsize")          # a built-in module: no file
    assert obj == sys.maxsize and path is None
    with pytest.raises(ValueError, match=r"has no attribute 'nope' \(it has: ") as err:
        import_target("agents.benchmark.policyref:nope")
    listed = str(err.value).split("(it has: ")[1].rstrip(")").split(", ")
    assert len(listed) == 20 and listed == sorted(listed)      # the first 20 public names
    f = tmp_path / "mine.py"
    f.write_text("class P:\n    def predict(self, obs, state=None, episode_start=None, deterministic=True):\n"
                 "        return obs, state\nVALUE = 7\n")
    obj, path = import_target(f"{f}:P")
    assert obj.__name__ == "P" and path == f
    again, _ = import_target(f"{f}:P")
    assert again is obj                                          # one module per file
    assert import_target(f"{f}:VALUE")[0] == 7
    with pytest.raises(ValueError, match=r"^'nothing' is not 'module:Name' nor 'path/to/file.py:Name'$"):
        import_target("nothing")
    with pytest.raises(ValueError, match=r"^policy file not found: .*gone.py$"):
        import_target(f"{tmp_path / 'gone.py'}:P")
    with pytest.raises(ValueError, match=r"^cannot import module 'no_such_mod_xyz' for policy 'no_such_mod_xyz:P': "):
        import_target("no_such_mod_xyz:P")
    with pytest.raises(ValueError, match=rf"^'{f}:Q': 'geosk_user_policy_[0-9a-f]{{16}}' has no attribute 'Q' \(it "
                                         r"has: P, VALUE\)$"):
        import_target(f"{f}:Q")
    with pytest.raises(ValueError, match=r"has no attribute 'nope' \(it has: .*PolicyRef"):
        import_target("agents.benchmark.policyref:PolicyRef.nope")
    bad = tmp_path / "bad.py"
    bad.write_text("raise RuntimeError('boom')\n")
    with pytest.raises(ValueError, match=r"^importing the policy file .*bad.py failed: RuntimeError: boom$"):
        import_target(f"{bad}:P")
    assert not [k for k, m in sys.modules.items() if k.startswith("geosk_user_policy_")
                and getattr(m, "__file__", "") == str(bad)]             # a failed import leaves no module behind
    (tmp_path / "boom_mod_xyz.py").write_text("raise KeyError('k')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ValueError, match=r"^importing module 'boom_mod_xyz' for policy 'boom_mod_xyz:P' failed: "
                                         r"KeyError: 'k'$"):
        import_target("boom_mod_xyz:P")
    empty = tmp_path / "empty.py"
    empty.write_text("_hidden = 1\n")
    with pytest.raises(ValueError, match=r"\(it has: nothing public\)$"):
        import_target(f"{empty}:P")


def test_policy_env_factories_and_checks():
    assert declared_policy_env(_Pol(), "p") == {"action_mode": "pulse"}
    assert declared_policy_env(object(), "p") == {}
    d = declared_policy_env(_Pol, "p")
    d["x"] = 1
    assert _Pol.policy_env == {"action_mode": "pulse"}             # a copy

    class _Bad:
        policy_env = [("action_mode", "pulse")]

    with pytest.raises(ValueError, match=r"^p: policy_env must be a mapping of action_mode / action_frame, got "):
        declared_policy_env(_Bad, "p")
    cfg = GeoSKConfig(episode_days=1.0)
    seen = []
    assert isinstance(call_factory(lambda c: seen.append(c) or _Pol(), cfg, "f"), _Pol) and seen == [cfg]
    assert isinstance(call_factory(lambda: _Pol(), cfg, "f"), _Pol)
    assert isinstance(call_factory(lambda *a: _Pol() if a == (cfg,) else None, cfg, "f"), _Pol)
    assert isinstance(call_factory(lambda *, k=1: _Pol(), cfg, "f"), _Pol)     # keyword-only: called bare
    assert call_factory(str, cfg, "f") == str(cfg)                           # a builtin without a signature: given cfg
    with pytest.raises(ValueError, match=r"^building policy 'f' failed: ZeroDivisionError: division by zero$"):
        call_factory(lambda c: 1 / 0, cfg, "f")
    p = _Pol()
    assert check_is_policy(p, "p", "s") is p
    with pytest.raises(ValueError, match=r"^'p' \(src\) is not a policy: int has no predict\(obs\) method "
                                         r"\(agents.policies.base.Policy is the interface\)$"):
        check_is_policy(3, "p", "src")


def test_pickling_and_checksums(tmp_path):
    check_picklable(PolicyRef("a", "object", _Pol()))
    check_picklable(PolicyRef("a", "name", "x"))
    check_picklable(PolicyRef("a", "import", "m:C"))
    with pytest.raises(ValueError, match=r"^policy 'l' \(python object .*\) cannot be sent to worker processes \(.*\); "
                                         r"run it with workers=1, or give it as 'module:Class' so that each worker "
                                         r"imports it$"):
        check_picklable(PolicyRef("l", "object", lambda c: None))
    f = tmp_path / "p.py"
    f.write_bytes(b"x = 1\n")
    assert file_sha256(f) == {"p.py": hashlib.sha256(b"x = 1\n").hexdigest()}
    assert file_sha256(None) == {} and file_sha256(tmp_path / "none.py") == {} and file_sha256(tmp_path) == {}
