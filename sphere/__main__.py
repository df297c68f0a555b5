"""``python -m sphere``: the paper's tables recomputed (see :mod:`sphere.cli`)."""

from .cli import sphere_command

if __name__ == "__main__":  # pragma: no cover
    sphere_command(prog_name="python -m sphere")
