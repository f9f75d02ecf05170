import importlib

import grasp


def test_every_public_name_imports_and_is_listed_once():
    assert len(grasp.__all__) == len(set(grasp.__all__))
    assert grasp.__all__ == sorted(grasp.__all__)
    for name in grasp.__all__:
        assert getattr(grasp, name) is not None, name


def test_error_hierarchy():
    from grasp import errors

    for cls in (
        errors.ValidationError,
        errors.UnknownNameError,
        errors.ProblemFileError,
        errors.KinematicsError,
        errors.SolverError,
    ):
        assert issubclass(cls, errors.GraspError)
    assert issubclass(errors.ValidationError, ValueError)
    assert issubclass(errors.UnknownNameError, KeyError)


def test_cli_commands_import():
    from grasp import cli

    for name in cli.COMMANDS:
        assert hasattr(importlib.import_module(f"grasp.cli.{name}"), "register")
