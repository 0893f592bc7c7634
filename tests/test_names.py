"""Unicode scenario names (issue 20, item 9): accepted in any script, folder names safe."""

from __future__ import annotations

import unicodedata

import pytest

from camt_mpc.errors import ConfigError
from camt_mpc.sim.config import scenario_from_dict


@pytest.mark.parametrize("name", ["Überlandfahrt", "городской-цикл", "市街地_1", "नगर",
                                  "Ελληνικά.v2", "scenario2", "été-2026"])
def test_names_in_a_users_language_are_accepted(name):
    cfg = scenario_from_dict({"scenario": {"base": "scenario1", "name": name}})
    assert cfg.name == unicodedata.normalize("NFC", name)


def test_decomposed_input_names_the_same_folder():
    nfd = unicodedata.normalize("NFD", "été")
    assert nfd != "été"
    assert scenario_from_dict({"scenario": {"base": "scenario1", "name": nfd}}).name == "été"


@pytest.mark.parametrize("name", ["a/b", "a\\b", "a\u200bb", "a\tb", "CON", "con.txt", "lpt1",
                                  "x.", " lead", "a b", "€uro", "ü/..", "\u0301a"])
def test_unsafe_names_are_one_line_errors(name):
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict({"scenario": {"base": "scenario1", "name": name}})
    msg = str(exc.value)
    assert exc.value.field == "scenario.name" and "\n" not in msg and "folder" in msg


def test_a_unicode_name_makes_its_folder(tmp_path, monkeypatch):
    """Without --out the results go to results/simulate/<name>: the folder is the NFC name
    (given decomposed in the file here), and the run it holds is that scenario's."""
    import json

    from camt_mpc.cli import main

    scen = tmp_path / "s.toml"
    scen.write_text('[scenario]\nbase = "scenario1"\nname = "' + unicodedata.normalize(
        "NFD", "Überland") + '"\n[simulation]\nt_end_s = 0.05\n', encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", str(scen), "--controllers", "baseline", "--no-figures",
                 "--quiet"]) == 0
    root = tmp_path / "results" / "simulate"
    assert [p.name for p in root.iterdir()] == ["Überland"]          # NFC, one folder
    run = root / "Überland" / "baseline"
    cfg = json.loads((run / "config.json").read_text(encoding="utf-8"))
    assert cfg["scenario"]["scenario"]["name"] == "Überland"
    assert json.loads((run / "metrics.json").read_text())["controller"] == "baseline"
