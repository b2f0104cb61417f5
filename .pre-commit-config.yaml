# Git hooks: `make pre-commit` installs them; they run the same checks as `make lint`, from the
# project's own venv (so the tool versions are the ones pyproject.toml pins), on every commit.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (bot_env, agents)
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        types: [python]
      - id: large-files
        name: no file over 2 MB
        entry: bash -c 'for f in "$@"; do s=$(stat -c %s "$f"); if [ "$s" -gt 2000000 ]; then echo "$f is $s bytes (> 2 MB): keep the repository small"; exit 1; fi; done' --
        language: system
