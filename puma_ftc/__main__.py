"""``python -m puma_ftc``: the ``puma-ftc`` command (:func:`puma_ftc.cli.main`), for an
environment whose scripts folder is not on the PATH."""

from .cli import main

if __name__ == "__main__":
    raise SystemExit(main())
