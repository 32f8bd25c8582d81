"""The documents' links lead somewhere: every relative link in the README and in the files it
links to names a file of the checkout and, after a `#`, a heading of that file (as GitHub turns
a heading into an anchor), so moving a section cannot leave a reader at a dead link."""

import re
from pathlib import Path

import pytest

from .conftest import REPO

LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
HEADING = re.compile(r"^#{1,6} +(.+?) *$", re.MULTILINE)


def anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, markup and punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]", "", heading.lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.DOTALL)  # a code block's `#` is no heading
    return {anchor(h) for h in HEADING.findall(text)}


def links(path: Path) -> list[tuple[Path, str]]:
    """Each relative link of a Markdown file: (the file it names, its anchor or "")."""
    out = []
    for target in LINK.findall(path.read_text()):
        if re.match(r"[a-z]+:", target):
            continue  # a URL
        file, _, fragment = target.partition("#")
        out.append(((path.parent / file).resolve() if file else path, fragment))
    return out


@pytest.mark.parametrize(
    "heading, expected",
    [
        (
            "Measured (this project's 2-core development machine, no GPU)",
            "measured-this-projects-2-core-development-machine-no-gpu",
        ),
        ("MEVA DEV through a detector's errors", "meva-dev-through-a-detectors-errors"),
        ("Speed against LiDAR (BrnoCompSpeed)", "speed-against-lidar-brnocompspeed"),
        ("The `ground` projector", "the-ground-projector"),
    ],
)
def test_anchor_is_githubs(heading, expected):
    assert anchor(heading) == expected


def test_every_relative_link_of_the_documents_leads_to_a_file_and_heading():
    documents, seen, dead = [REPO / "README.md"], set(), []
    while documents:
        document = documents.pop()
        if document in seen:
            continue
        seen.add(document)
        for file, fragment in links(document):
            if not file.exists():
                dead.append(f"{document.relative_to(REPO)}: {file} does not exist")
            elif fragment and (file.suffix != ".md" or fragment not in anchors(file)):
                dead.append(f"{document.relative_to(REPO)}: no heading #{fragment} in {file.name}")
            elif file.suffix == ".md":
                documents.append(file)
    assert (REPO / "core/bench/RECORD.md") in seen
    assert not dead, "\n".join(dead)
