# The hooks CI runs (.ci/lint), at the versions pyproject.toml's `lint` extra pins.
# pip install -e '.[test,lint,docs]' && pre-commit install
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --fix
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format
        entry: ruff format
        language: system
        types: [python]
      - id: lint-imports
        name: the import contract of the layers (lint-imports)
        entry: lint-imports
        language: system
        pass_filenames: false
        types: [python]
      - id: pyright
        name: pyright (basic) over bmo3d and tests
        entry: pyright bmo3d tests
        language: system
        pass_filenames: false
        types: [python]
