"""No command changes any of its inputs: the checksum of every file under the inputs' folder is the
same before and after each verb, run the way most likely to collide with them (outputs written
into the inputs' own folder, names that a made-up output name could equal)."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest

from uprightnet.cli.main import main
from uprightnet.examples import example_path


def _checksums(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.fixture
def photos(tmp_path: Path) -> Path:
    """A set in the manifest format whose names collide once flattened: ``a.jpg``, ``sub/a.jpg``,
    ``sub__a.jpg`` (the shipped example room, with its truth)."""
    folder = tmp_path / "photos"
    (folder / "sub").mkdir(parents=True)
    truth = json.loads(example_path().with_suffix(".json").read_text())
    entries = []
    for i, name in enumerate(("a.jpg", "sub/a.jpg", "sub__a.jpg")):
        shutil.copyfile(example_path(), folder / name)
        entries.append(
            {"id": f"p{i}", "image": name, **{k: truth[k] for k in ("width", "height", "K", "up")}}
        )
    (folder / "manifest.json").write_text(json.dumps({"entries": entries}))
    return folder


@pytest.mark.parametrize(
    "verb",
    [
        ["predict", "{in}", "--json", "--method", "network"],
        ["predict", "{in}", "--method", "network", "--viz", "{in}"],
        ["straighten", "{in}", "-o", "{in}", "--method", "network", "--no-progress"],
        ["straighten", "{in}/a.jpg", "{in}/sub/a.jpg", "-o", "{in}", "--method", "network"],
        ["evaluate", "--data", "{in}", "--out", "{in}", "--method", "network", "--no-progress"],
    ],
    ids=[
        "predict",
        "predict-viz-into-inputs",
        "straighten-into-inputs",
        "straighten-two-of-one-name",
        "evaluate",
    ],
)
def test_no_verb_changes_an_input(photos: Path, verb: list[str], capsys):
    before = _checksums(photos)
    main([part.replace("{in}", str(photos)) for part in verb])
    capsys.readouterr()
    after = _checksums(photos)
    changed = [name for name, digest in before.items() if after.get(name) != digest]
    assert not changed, f"{verb[0]} changed {changed}"
