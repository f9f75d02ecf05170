"""`grasp fit` reads European CSVs, picks columns, and catches mm data given as metres."""

import json

import numpy as np
import pytest

from grasp.cli import main
from grasp.contact.fitting import fit_power_law
from grasp.contact.materials import material

LAW = material("RTV 23").law("hemicylinder")
N = np.geomspace(1.0, 100.0, 10).tolist()
A_MM = (np.asarray(LAW.half_width(N)) * 1e3 * (1.0 + 0.01 * np.sin(np.arange(10)))).tolist()


def _fit(capsys, path, *argv):
    code = main(["fit", str(path), "--json", *argv])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(captured.out)


def test_semicolons_and_decimal_commas(tmp_path, capsys):
    text = "Kraft [N];Breite [mm]\n" + "".join(
        f"{n:.6f};{a:.6f}\n".replace(".", ",") for n, a in zip(N, A_MM, strict=True)
    )
    path = tmp_path / "de.csv"
    path.write_text(text, encoding="utf-8")
    out = _fit(capsys, path, "--units", "mm")
    ref = fit_power_law(np.round(N, 6), np.round(A_MM, 6) * 1e-3)
    assert out["gamma"] == pytest.approx(ref.gamma, rel=1e-12)
    assert out["c"] == pytest.approx(ref.c, rel=1e-12)


def test_tabs_with_decimal_commas(tmp_path, capsys):
    text = "".join(f"{n:.6f}\t{a:.6f}\n".replace(".", ",") for n, a in zip(N, A_MM, strict=True))
    path = tmp_path / "tab.csv"
    path.write_text(text, encoding="utf-8")
    assert _fit(capsys, path, "--units", "mm")["n_points"] == len(N)


@pytest.mark.parametrize("columns", ["2,4", "force,width", "force,4"])
def test_columns_pick_two_of_several(tmp_path, capsys, columns):
    rows = [f"{i},{n!r},x{i},{a!r}\n" for i, (n, a) in enumerate(zip(N, A_MM, strict=True))]
    path = tmp_path / "wide.csv"
    path.write_text("id,force,note,width\n" + "".join(rows), encoding="utf-8")
    out = _fit(capsys, path, "--units", "mm", "--columns", columns)
    ref = fit_power_law(N, np.array(A_MM) * 1e-3)
    assert out["gamma"] == pytest.approx(ref.gamma, rel=1e-12)


@pytest.mark.parametrize(
    ("columns", "words"),
    [
        (None, ["4 columns", "'force'", "--columns"]),
        ("2", ["expected two columns"]),
        ("2,9", ["no column '9'", "4 columns"]),
        ("speed,width", ["no column 'speed'"]),
        ("2,2", ["two different columns"]),
        ("1,3", ["column 3 (half-width)", "'x0'"]),
    ],
)
def test_bad_columns_exit_2_with_a_message(tmp_path, capsys, columns, words):
    rows = [f"{i},{n!r},x{i},{a!r}\n" for i, (n, a) in enumerate(zip(N, A_MM, strict=True))]
    path = tmp_path / "wide.csv"
    path.write_text("id,force,note,width\n" + "".join(rows), encoding="utf-8")
    argv = ["fit", str(path), "--units", "mm"] + ([] if columns is None else ["--columns", columns])
    assert main(argv) == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err


def test_mm_data_read_as_metres_is_refused_with_the_fix(tmp_path, capsys):
    path = tmp_path / "mm.csv"
    path.write_text("".join(f"{n!r},{a!r}\n" for n, a in zip(N, A_MM, strict=True)))
    assert main(["fit", str(path), "--units", "m"]) == 2
    err = capsys.readouterr().err
    assert "did you mean --units mm?" in err
    assert main(["fit", str(path), "--units", "mm"]) == 0


def test_tenth_of_mm_data_as_metres_warns_on_stderr(tmp_path, capsys):
    path = tmp_path / "big.csv"
    path.write_text("".join(f"{n!r},{a / 10!r}\n" for n, a in zip(N, A_MM, strict=True)))
    assert main(["fit", str(path), "--units", "m"]) == 0
    captured = capsys.readouterr()
    assert "grasp fit: warning:" in captured.err
    assert "did you mean --units mm?" in captured.err
    assert "above 0.1 m" in captured.out  # the table's warning line says it too
