"""The loads CSV: one row per load case, one column per model input; mistakes named by line and column."""

import numpy as np
import pytest

from hardpoints.errors import InputError
from hardpoints.fit import Loads
from hardpoints.io.loads import loads_csv_text, read_loads


def _write(tmp_path, text: str):
    path = tmp_path / "loads.csv"
    path.write_bytes(text.encode("utf-8"))
    return path


def test_a_loads_file_is_read_in_file_order_with_any_column_order(tmp_path):
    path = _write(tmp_path, '\ufeffrack , Load_Case,fz\r\n-40,"fz1000, left",1000\r\n\r\n0, b ,4e3\r\n')
    loads = read_loads(path)
    assert loads.load_cases == ("fz1000, left", "b")
    np.testing.assert_array_equal(loads.inputs["fz"], [1000.0, 4000.0])
    np.testing.assert_array_equal(loads.inputs["rack"], [-40.0, 0.0])
    assert loads.source == str(path)


def test_the_text_written_reads_back_exactly(tmp_path):
    loads = Loads(("a", "b"), {"fz": [1000.1, 1 / 3], "rack": [-40.0, 1e-7]})
    back = read_loads(_write(tmp_path, loads_csv_text(loads)))
    assert back.load_cases == loads.load_cases
    for name in loads.inputs:
        np.testing.assert_array_equal(back.inputs[name], loads.inputs[name])


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", r"loads.csv: the file is empty"),
        ("load_case,fz\n", r"loads.csv: a header and no load case"),
        ("case,fz\na,1\n", r"loads.csv, line 1: no load_case column"),
        ("load_case;fz\na;1\n", r"loads.csv, line 1: the header is separated by semicolons"),
        ("load_case,fz,fz\na,1,2\n", r"loads.csv, line 1: column 'fz' is named twice"),
        ("load_case,fz\na,1,2\n", r"loads.csv, line 2: 3 fields where the header \(line 1\) names 2"),
        ("load_case,fz\na,1\na,2\n", r"loads.csv, line 3: load case 'a' is given twice \(first on line 2\)"),
        ("load_case,fz\n ,1\n", r"loads.csv, line 2: the load_case is empty"),
        ('load_case,fz\na,"1,5"\n', r"loads.csv, line 2, column 'fz': '1,5' is not a number"),
        ("load_case,fz\na,nan\n", r"loads.csv, line 2, column 'fz': 'nan' is not a number"),
        ("load_case,fz\na,4000N\n", r"loads.csv, line 2, column 'fz': '4000N' is not a number"),
        ("load_case,fz\na,1e400\n", r"loads.csv, line 2, column 'fz': 1e400 is beyond"),
    ],
)
def test_a_bad_loads_file_is_named_with_its_line(tmp_path, text, match):
    with pytest.raises(InputError, match=match):
        read_loads(_write(tmp_path, text))


def test_a_missing_loads_file_is_named(tmp_path):
    with pytest.raises(InputError, match=r"nothing.csv: loads file not found"):
        read_loads(tmp_path / "nothing.csv")
