"""Reading a TOML file: every I/O and syntax error becomes one ConfigError naming the file."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from conebot.errors import ConfigError


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, turning every I/O and syntax error into :class:`ConfigError`.

    Raises:
        ConfigError: Naming the file and what is wrong with it.
    """
    p = Path(path)
    if str(path) == "":
        raise ConfigError("an empty path was given; expected a TOML file")
    try:
        with p.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{p}: file not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{p}: is a directory, expected a TOML file") from None
    except PermissionError:
        raise ConfigError(f"{p}: permission denied") from None
    except OSError as exc:  # ENOTDIR, ENAMETOOLONG, ELOOP, ...
        raise ConfigError(f"{p}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not valid UTF-8 text ({exc.reason})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: invalid TOML: {exc}") from None
