# pre-commit hooks: `pip install pre-commit && pre-commit install --hook-type pre-commit
# --hook-type commit-msg`. Local hooks only (they run the ruff of your environment, so no
# hook repository is downloaded); tests/test_lint.py runs the same two ruff commands in CI.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: python -m ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: python -m ruff format --check --force-exclude
        language: system
        types: [python]
      - id: commit-subject
        name: commit subject <= 72 characters
        entry: python .ci/commit_msg.py
        language: system
        stages: [commit-msg]
