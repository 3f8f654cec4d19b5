"""Output paths that cannot collide (:func:`uprightnet.cli.common.output_paths`): no two outputs of
a run share a path, no output is an input, on case-insensitive file systems too; and
``straighten`` replayed on the trees where it once wrote over a photo."""

from __future__ import annotations

import hashlib
import unicodedata
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uprightnet.cli.common import output_paths
from uprightnet.cli.main import main
from uprightnet.examples import example_path

ROOT = Path("/photos-that-do-not-exist")
PARTS = ["a", "A", "sub", "Sub", "sub__a", "a__sub", "b.c", "é", "e\u0301", "a-2", "x y"]
SUFFIXES = [".jpg", ".JPG", ".jpeg", ".png", ".tif"]


def key(path: Path) -> str:
    return unicodedata.normalize("NFC", str(path)).casefold()


def viz_names(path: Path, name: str) -> tuple[str, str]:
    return f"{name}.overlay.jpg", f"{name}.maps.png"


def straighten_names(path: Path, name: str) -> tuple[str]:
    return (name if name.endswith(path.suffix) else name + path.suffix,)


trees = st.lists(
    st.tuples(
        st.lists(st.sampled_from(PARTS), min_size=0, max_size=2),
        st.sampled_from(PARTS),
        st.sampled_from(SUFFIXES),
    ),
    min_size=1,
    max_size=12,
)


@settings(max_examples=300, deadline=None)
@given(
    trees,
    st.sampled_from([(), ("sub",), ("Sub",), ("elsewhere",)]),
    st.sampled_from([viz_names, straighten_names]),
)
def test_no_two_outputs_share_a_path_and_none_is_an_input(tree, out, filenames):
    files = [ROOT.joinpath(*folders, stem + suffix) for folders, stem, suffix in tree]
    folder = ROOT.joinpath(*out)
    planned = output_paths(files, folder, filenames)
    assert set(planned) == set(files)
    outputs = [key(p) for outs in planned.values() for p in outs]
    assert len(outputs) == len(set(outputs)), "two outputs share a path"
    assert not set(outputs) & {key(f) for f in files}, "an output is an input"
    for path, outs in planned.items():
        assert all(p.parent == folder for p in outs)
        assert len(outs) == len(filenames(path, "n"))


def digests(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in folder.rglob("*")
        if p.is_file()
    }


@pytest.mark.parametrize("into", ["itself", "another"])
def test_straighten_writes_over_no_photo_and_drops_no_result(tmp_path, into):
    """The tree a user's ``straighten coll -o coll`` once lost a photo in: ``a.jpg``, ``sub/a.jpg``
    and ``sub__a.jpg`` (``sub/a.jpg`` written flat is ``sub__a.jpg``)."""
    coll = tmp_path / "coll"
    (coll / "sub").mkdir(parents=True)
    photo = example_path().read_bytes()
    for i, name in enumerate(["a.jpg", "sub/a.jpg", "sub__a.jpg"]):
        (coll / name).write_bytes(photo + bytes([i]))  # three distinct files, each a valid JPEG
    before = digests(coll)
    out = coll if into == "itself" else tmp_path / "coll_out"
    argv = ["straighten", str(coll), "-o", str(out), "--method", "network", "--no-progress", "--no-turns"]
    assert main(argv) == 0
    after = digests(coll)
    assert {k: after[k] for k in before} == before, "an input was changed"
    written = sorted(set(digests(out)) - (set(before) if out == coll else set()))
    assert len(written) == 3, written  # one result for each photo, none lost
