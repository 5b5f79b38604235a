"""The species table against the numbers printed in the paper's LaTeX source."""

import re

import pytest

from hoverfmu.fmus.common.species import SPECIES, species_parameters, table_ii


def _table(source, label):
    start = source.index(label)
    return source[start:source.index(r"\end{tabular}", start)]


def _number(text):
    text = text.replace(",", "").replace("\\textcolor{black}{", "").replace("}", "").strip()
    text = re.sub(r"(\d)-(\d\d)$", r"\1e-\2", text)  # the paper's '1.3179-07'
    return float(text)


def test_table_ii_matches_paper(paper_source):
    table = _table(paper_source, r"\label{tab:Model parameters}")
    for name in SPECIES:
        row = re.search(rf"^{name.capitalize()}\s*&(.*)\\\\", table, re.M).group(1)
        published = [_number(cell) for cell in row.split("&")]
        assert list(table_ii(name).values()) == pytest.approx(published, rel=1e-12), name


def test_frequency_matches_table_i(paper_source):
    table = _table(paper_source, r"\label{tab:morphological_parameters}")
    for name in SPECIES:
        row = re.search(rf"^{name.capitalize()}\s*&(.*)\\\\", table, re.M).group(1)
        assert species_parameters(name)["f"] == pytest.approx(_number(row.split("&")[0])), name


def test_es_parameters_match_table_iii(paper_source):
    table = _table(paper_source, r"\label{Tab: ESC_model_parameters}")
    for name in SPECIES:
        row = re.search(rf"{name.capitalize()}\}}(.*?)\\\\", table).group(1)
        a1, K1, a2, K2 = (_number(c) for c in row.split("&")[1:5])
        p = species_parameters(name)
        assert (p["a_z2"], p["K_z2"], p["a_wdot2"], p["K_wdot2"]) == pytest.approx((a1, K1, a2, K2)), name


def test_hawkmoth_defaults_to_authors_code_values():
    p = species_parameters("hawkmoth")
    assert (p["kd1"], p["kL"], p["kd2"], p["kd3"], p["I_F"]) == (0.0353739, 0.000621676, 0.33915, 16.5766, 1.37801e-7)
    assert "code" in p["sources"]["kd1"]
    assert species_parameters("hawkmoth", "table")["kd2"] == 0.3492


def test_unknown_species_is_rejected():
    with pytest.raises(KeyError, match="unknown species"):
        species_parameters("mosquito")
