"""Model files (issue 15, causes 9-11): parsed strictly, one DoF bound for fits, model files and
exports, only known provenance, bounded nesting; and PRB model data of the wrong type.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hostile_support import MODEL3, _cli, _one_error_line

import prbcas
from prbcas import Beam, LoadSet, PRBModel, fit_prb
from prbcas.core.limits import MAX_DOF
from prbcas.io import export as export_io
from prbcas.io.export import export_model, read_model


# -- causes 9 and 10: model files parsed strictly, one DoF bound -----------------------------------------------
def _model_doc(**changes):
    doc = export_io.model_document(MODEL3, config="x.toml")
    doc.update(changes)
    return doc


MODEL_CASES = [
    ("lengths strings", {"lengths": ["9", "9", "9"]}, "lengths[0] must be a number, got '9'"),
    ("phi0 booleans", {"phi0": [True, False, True]}, "phi0[0] must be a number, got True"),
    ("lengths nested", {"lengths": [[9, 9, 9]]}, "lengths[0] must be a number, got [9, 9, 9]"),
    ("misspelt tip_offset", {"tip_ofset": 0.5}, "unknown key 'tip_ofset' (did you mean 'tip_offset'?)"),
    ("subnormal stiffness", {"stiffness": [1e-320, 1, 1]}, "stiffness must lie in [1e-100, 1e+100]"),
    # variants
    ("stiffness ratio", {"stiffness": [1e-3, 1e8, 1.0]}, "stiffness spans a ratio max/min = 1e+11"),
    ("stiffness null", {"stiffness": None}, "stiffness must be a list of numbers, got NoneType"),
    ("stiffness a dict", {"stiffness": {"k1": 1}}, "stiffness must be a list of numbers, got dict"),
    ("dof a string", {"dof": "3"}, "dof must be the integer 3"),
    ("dof a float", {"dof": 3.0}, "dof must be the integer 3"),
    ("tip_offset a bool", {"tip_offset": True}, "tip_offset must be a finite number"),
    ("units in metres", {"units": {**PRBModel.UNITS, "lengths": "m"}}, "units.lengths must be 'mm'"),
    ("units a string", {"units": "SI"}, "units.units must be"),
    ("unknown key", {"stifness": [1, 1, 1]}, "unknown key 'stifness' (did you mean 'stiffness'?)"),
    ("2000 joints", {"dof": 2000, "lengths": [0.01] * 2000, "stiffness": [1.0] * 2000, "phi0": [0.0] * 2000},
     "lengths has 2000 entries; a model has at most 200 joints"),
    ("20000 joints", {"dof": 20000, "lengths": [0.01] * 20000, "stiffness": [1.0] * 20000, "phi0": [0.0] * 20000},
     "lengths has 20000 entries"),
    ("201 joints", {"dof": 201, "lengths": [0.1] * 201, "stiffness": [1.0] * 201, "phi0": [0.0] * 201},
     "at most 200 joints"),
]


@pytest.mark.parametrize("changes, fragment", [c[1:] for c in MODEL_CASES], ids=[c[0] for c in MODEL_CASES])
def test_model_files_are_parsed_strictly(tmp_path, changes, fragment):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(_model_doc(**changes)))
    with pytest.raises(ValueError) as info:
        read_model(path)
    assert fragment in str(info.value) and str(path) in str(info.value), str(info.value)


def test_a_bad_model_file_through_export_exits_2_quickly_and_writes_nothing(tmp_path, capsys):
    path = tmp_path / "big.json"
    path.write_text(json.dumps(_model_doc(dof=2000, lengths=[0.01] * 2000, stiffness=[1.0] * 2000, phi0=[0.0] * 2000)))
    code, _, err = _cli(["export", path, "--out", tmp_path / "gen", "-q"], capsys)
    assert code == 2
    _one_error_line(err, "at most 200 joints")
    assert not (tmp_path / "gen").exists()


def test_the_dof_bound_is_the_same_for_fits_model_files_and_exports(tmp_path):
    assert MAX_DOF == prbcas.planar.fit.joints.MAX_DOF == 200
    with pytest.raises(ValueError, match="<= 200"):
        fit_prb(Beam(5.0, 1.0), LoadSet([0, 0, 0.1]), dof=201)
    big = PRBModel(np.full(201, 0.1), np.ones(201), np.zeros(201))
    with pytest.raises(ValueError, match="at most 200 joints"):
        export_io.exported_functions(big)
    with pytest.raises(ValueError, match="at most 200 joints"):
        PRBModel.from_dict(big.to_dict())
    edge = PRBModel.from_dict(PRBModel(np.full(200, 0.1), np.ones(200), np.zeros(200)).to_dict())
    assert edge.dof == 200
    with pytest.raises(ValueError, match="stiffness must lie in"):  # and no NaN stiffness is exported
        export_model(PRBModel([9.0, 9.0, 9.0], [1e-320, 1.0, 1.0], [0.0, 0.0, 0.0]), tmp_path / "gen")
    assert not (tmp_path / "gen").exists()


def test_a_model_file_can_only_carry_known_provenance(tmp_path):
    """Variant: what write_model writes, read_model reads: unknown extra keys are refused on writing."""
    with pytest.raises(ValueError, match="not provenance keys"):
        export_io.write_model(MODEL3, tmp_path / "m.json", comment="x")
    path = export_io.write_model(MODEL3, tmp_path / "m.json", note="a note", config="c.toml")
    assert np.array_equal(read_model(path).parameters, MODEL3.parameters)


@pytest.mark.parametrize("depth, fragment", [(5000, "too deep to read"), (40, "nests deeper than 32 levels")])
def test_deeply_nested_model_json_is_refused(tmp_path, depth, fragment):
    path = tmp_path / "deep.json"
    path.write_text('{"lengths": [9, 9, 9], "stiffness": [1, 1, 1], "phi0": [0, 0, 0], "info": '
                    + "[" * depth + "]" * depth + "}")
    with pytest.raises(ValueError, match=fragment):
        read_model(path)


@pytest.mark.parametrize("extra", [{"tip_offset": "x"}, {"tip_offset": None}, {"base_length": [1.0]}, {"info": 5},
                                   {"dof": None}], ids=["tip_offset str", "tip_offset None", "base_length list",
                                                        "info int", "dof None"])
def test_prb_model_data_of_the_wrong_type_gives_value_error(extra):
    data = {"lengths": [1.0, 1.0], "stiffness": [1.0, 1.0], "phi0": [0.0, 0.0], **extra}
    with pytest.raises(ValueError, match=next(iter(extra))):
        PRBModel.from_dict(data)
