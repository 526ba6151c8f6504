"""``tomllib`` (Python >= 3.11) or its backport ``tomli``, for the TOML readers."""

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

__all__ = ["tomllib"]
