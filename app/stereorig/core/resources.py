"""Finds run-time resources both in an installed wheel and in a source checkout."""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path


@lru_cache(maxsize=1)
def resources_dir() -> Path:
    here = Path(__file__).resolve().parent.parent  # .../stereorig
    installed = here / "resources"  # wheel: force-included as stereorig/resources
    if installed.is_dir():
        return installed
    checkout = here.parent.parent / "resources"  # checkout: <repo>/app/stereorig -> <repo>
    if checkout.is_dir():
        return checkout
    raise FileNotFoundError("stereorig resources folder not found (broken installation)")


def resource_path(*parts: str) -> Path:
    p = resources_dir().joinpath(*parts)
    if not p.exists():
        raise FileNotFoundError(f"missing resource {'/'.join(parts)} (broken installation)")
    return p


def load_json_resource(*parts: str):
    return json.loads(resource_path(*parts).read_text(encoding="utf-8"))
