# `pre-commit install` once per clone: every commit is then checked and formatted with the
# project's own ruff (the venv's, pinned by pyproject; no download). CI runs the same checks
# (`make lint`: ruff check and ruff format --check).
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/ruff format --force-exclude
        language: system
        types: [python]
