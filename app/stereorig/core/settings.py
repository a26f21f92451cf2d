"""Application settings: a versioned JSON file in the platform's user config folder, loaded
tolerantly (a damaged file is set aside with a warning, unknown keys are dropped). Tests point
STEREORIG_CONFIG_DIR elsewhere so they never touch the user's file."""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

from stereorig.core.atomic import atomic_write_text

log = logging.getLogger("stereorig.settings")
SETTINGS_VERSION = 1
KNOWN_KEYS = {"window", "last_source", "pages", "recent_calibration"}


def config_dir() -> Path:
    env = os.environ.get("STEREORIG_CONFIG_DIR")
    if env:
        return Path(env)
    from platformdirs import user_config_dir

    return Path(user_config_dir("stereorig", appauthor=False))


def settings_path() -> Path:
    return config_dir() / "settings.json"


def load_settings() -> tuple[dict, list[str]]:
    """(settings, warnings). Never raises for a bad file."""
    path = settings_path()
    warnings: list[str] = []
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return {}, warnings
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        warnings.append(f"the settings file {path} is damaged and was ignored ({e})")
        try:
            path.replace(path.with_suffix(".damaged.json"))
        except OSError:
            pass
        return {}, warnings
    if not isinstance(data, dict) or data.get("version") != SETTINGS_VERSION:
        warnings.append(f"the settings file {path} has an unknown format and was ignored")
        return {}, warnings
    unknown = set(data) - KNOWN_KEYS - {"version"}
    if unknown:
        warnings.append(f"unknown settings dropped: {', '.join(sorted(unknown))}")
    out = {k: v for k, v in data.items() if k in KNOWN_KEYS}
    for w in warnings:
        log.warning(w)
    return out, warnings


def save_settings(settings: dict) -> Path:
    data = {"version": SETTINGS_VERSION, **{k: v for k, v in settings.items() if k in KNOWN_KEYS}}
    return atomic_write_text(settings_path(), json.dumps(data, indent=1, default=str))
