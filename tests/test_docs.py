"""The README and docs/: every relative link resolves, the README stays short enough for the
people who use the tool, and the dependency notes name every dependency pyproject.toml lists."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
README_MAX_LINES = 260

# [text](target) and ![alt](target), with an optional "title"
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^(```|~~~).*?^\1[ \t]*$", re.S | re.M)
INLINE_CODE = re.compile(r"`[^`\n]*`")


def relative_links(text: str) -> list[str]:
    """The link targets to check: not in code, not web or mail, not a pure #anchor; the
    #fragment stripped."""
    text = INLINE_CODE.sub("", FENCE.sub("", text))
    out = []
    for target in LINK.findall(text):
        if re.match(r"(?i)(https?|mailto|ftp):", target) or target.startswith("#"):
            continue
        out.append(target.split("#", 1)[0])
    return out


def broken_links(path: Path) -> list[str]:
    return [t for t in relative_links(path.read_text(encoding="utf-8")) if not (path.parent / t).exists()]


def test_the_link_finder_sees_links_and_skips_what_it_should():
    text = (
        "![shot](docs/screenshots/a.png) [guide](docs/x.md#step-2) [web](https://example.org) "
        "[mail](mailto:a@b.c) [here](#set-up) `[not](code.md)`\n```\n[no](block.md)\n```\n"
    )
    assert relative_links(text) == ["docs/screenshots/a.png", "docs/x.md"]


@pytest.mark.parametrize("path", [README, *DOCS], ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(path):
    assert broken_links(path) == [], f"{path.relative_to(ROOT)}: links to files that do not exist"


def test_a_broken_link_is_caught(tmp_path):
    (tmp_path / "there.md").write_text("x")
    doc = tmp_path / "doc.md"
    doc.write_text("[ok](there.md) [ok too](there.md#part) [gone](missing.md) ![gone](img/none.png)\n")
    assert broken_links(doc) == ["missing.md", "img/none.png"]


def test_readme_is_short():
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= README_MAX_LINES, (
        f"README.md has {n} lines (at most {README_MAX_LINES}): move detail to docs/"
    )


def test_the_docs_exist_that_the_readme_points_to():
    names = {p.name for p in DOCS}
    assert {"accuracy.md", "performance.md", "robustness.md", "architecture.md", "formats.md"} <= names


def _pyproject_requirements() -> set[str]:
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    reqs = list(meta["build-system"]["requires"]) + list(meta["project"]["dependencies"])
    for extra in meta["project"].get("optional-dependencies", {}).values():
        reqs += extra
    names = {re.split(r"[<>=!~;\[ ]", r, maxsplit=1)[0] for r in reqs}
    return names - {"stereorig"}


def test_architecture_says_why_for_every_dependency():
    deps = _pyproject_requirements()
    assert {"numpy", "opencv-python-headless", "PySide6-Essentials", "pytest", "hatchling"} <= deps, deps
    table = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    missing = sorted(d for d in deps if not re.search(rf"(?<![\w-]){re.escape(d)}(?![\w-])", table))
    assert missing == [], f"docs/architecture.md does not say why these are dependencies: {missing}"
