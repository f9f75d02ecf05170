"""``grasp solve <folder>`` says it is a folder and what it expects (not "no such file")."""

from grasp.cli import main


def test_solve_of_a_folder_says_it_is_a_folder(tmp_path, capsys):
    assert main(["solve", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path) in err
    assert "is a folder, not a problem file" in err and "problem file (.toml)" in err
    assert "no such file" not in err


def test_solve_of_a_folder_names_the_problem_files_in_it(tmp_path, capsys):
    (tmp_path / "grip.toml").write_text("")
    (tmp_path / "notes.txt").write_text("")
    assert main(["solve", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "is a folder" in err and "grip.toml" in err and "notes.txt" not in err


def test_missing_file_still_says_no_such_file(tmp_path, capsys):
    assert main(["solve", str(tmp_path / "missing.toml")]) == 2
    assert "no such file" in capsys.readouterr().err
