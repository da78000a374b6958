# pre-commit install   (then the hooks run on every commit; `pre-commit run --all-files` runs them once)
# The hooks use the project's own virtual environment (make test creates it), so the versions
# are those of pyproject.toml's test extras and nothing is downloaded.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff (lint, pyproject.toml config)
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (public API modules, pyproject.toml config)
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        types: [python]
      - id: architecture
        name: layering and import cycles (tools/architecture.py)
        entry: .venv/bin/python tools/architecture.py
        language: system
        pass_filenames: false
        types: [python]
      - id: exports-fresh
        name: committed closed-form exports match the derivation
        entry: .venv/bin/python -m pytest -q tests/model/test_exports.py
        language: system
        pass_filenames: false
        files: ^granfric/model/
