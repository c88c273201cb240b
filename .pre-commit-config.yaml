# pre-commit hooks: the same checks as scripts/check_format.sh, with the same pinned tools from
# PyPI (requirements-dev.txt). Install once with `pre-commit install`.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --force-exclude
        language: python
        additional_dependencies: ["ruff==0.17.7"]
        types_or: [python, pyi, jupyter]
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude --check
        language: python
        additional_dependencies: ["ruff==0.17.7"]
        types_or: [python, pyi, jupyter]
      - id: clang-format
        name: clang-format
        entry: clang-format --dry-run --Werror
        language: python
        additional_dependencies: ["clang-format==23.1.5"]
        types_or: [c++]
