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


def test_a_unicode_name_makes_its_folder(tmp_path):
    from camt_mpc.cli import main

    scen = tmp_path / "s.toml"
    scen.write_text('[scenario]\nbase = "scenario1"\nname = "Überland"\n'
                    '[simulation]\nt_end_s = 0.05\n', encoding="utf-8")
    out = tmp_path / "out" / "Überland"
    assert main(["simulate", str(scen), "--controllers", "baseline", "--no-figures", "--quiet",
                 "--out", str(out)]) == 0
    assert (out / "baseline" / "metrics.json").exists()
