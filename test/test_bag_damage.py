"""Damaged bags: every reader checks chunk CRCs and refuses a damaged chunk with one line
naming the file and the byte offset; ``bag info`` lists the damaged chunks; ``bag repair``
keeps every intact chunk and says how many messages it dropped.

The oracle is the undamaged bag itself: whatever a tool reads from a damaged copy is either
exactly what the original holds, or the tool fails with a :class:`BagError` (one line,
naming the file); a repaired copy holds only messages of the original.  A property-based
test (hypothesis) overwrites, truncates and swaps bytes of a real bag; ``bench/fuzz.py``
runs the same properties over 10,000 cases (``HOVERCRAFT_FUZZ_EXAMPLES``).
"""

from __future__ import annotations

import shutil
from collections import Counter
from pathlib import Path

import pytest
from fuzzing import fuzz_settings
from hypothesis import example, given
from hypothesis import strategies as st

from hovercraft_sim.bag import BagError, BagReader, repair_bag
from hovercraft_sim.commands import cli
from hovercraft_sim.commands.bag_cli import bag_info
from hovercraft_sim.data.player import Player, PlayOptions

NS = "/hovercraft"


def run_batch(out: Path) -> Path:
    """``hovercraft run`` of the S-turn start for 5 s (4 chunks); the bag directory."""
    assert cli.main(["run", "--world", "s_turn", "--start", "0.5,0.35,45", "--duration", "5",
                     "--out", str(out), "--quiet"]) in (0, 1)
    (bag,) = [p for p in out.iterdir() if p.is_dir()]
    return bag


@pytest.fixture(scope="module")
def original(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run_batch(tmp_path_factory.mktemp("original"))


@pytest.fixture(scope="module")
def original_messages(original: Path) -> list[tuple[str, int, int, bytes]]:
    return list(BagReader(original).raw_messages())


def mcap_of(bag: Path) -> Path:
    (mcap,) = bag.glob("*.mcap")
    return mcap


def damaged_copy(original: Path, target: Path, offset: int, data: bytes) -> Path:
    """A copy of the bag with ``data`` written over the .mcap at ``offset``."""
    if target.exists():
        shutil.rmtree(target)
    shutil.copytree(original, target)
    with open(mcap_of(target), "r+b") as f:
        f.seek(offset)
        f.write(data)
    return target


def chunk_offsets(bag: Path) -> list[tuple[int, int]]:
    """(offset, length) of every chunk, from the summary."""
    summary = BagReader(bag)._summaries[0]
    return sorted((c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes)


def second_chunk_flipped(original: Path, target: Path, length: int) -> tuple[Path, int]:
    """A copy of the bag with ``length`` bytes in the middle of its second chunk inverted,
    and that chunk's offset."""
    offset, chunk_length = chunk_offsets(original)[1]
    at = offset + chunk_length // 2
    with open(mcap_of(original), "rb") as f:
        f.seek(at)
        flipped = bytes(b ^ 0xFF for b in f.read(length))
    return damaged_copy(original, target, at, flipped), offset


def chunk_messages(bag: Path, offset: int) -> int:
    """How many messages the chunk at ``offset`` holds."""
    from hovercraft_sim.bag.integrity import chunk_records, read_chunk_at

    with open(mcap_of(bag), "rb") as f:
        size = f.seek(0, 2)
        index = next(c for c in BagReader(bag)._summaries[0].chunk_indexes
                     if c.chunk_start_offset == offset)
        records = chunk_records(read_chunk_at(f, offset, index.chunk_length, size))
    return sum(1 for r in records if type(r).__name__ == "Message")


@pytest.mark.parametrize(("where", "length"), [("inside", 400), ("zstd", 64)],
                         ids=["400-bytes-overwritten", "64-bytes-flipped-in-zstd-data"])
def test_a_damaged_chunk_is_refused_listed_and_left_out_by_repair(
        original: Path, original_messages: list, tmp_path: Path, where: str,
        length: int, capsys: pytest.CaptureFixture[str]) -> None:
    bag, offset = second_chunk_flipped(original, tmp_path / "bag", length)
    mcap = mcap_of(bag)
    with pytest.raises(BagError, match=f"^{mcap}: damaged chunk at offset {offset} "):
        list(BagReader(bag).raw_messages())
    for command in (["export", str(bag), "--csv", str(tmp_path / "csv")],
                    ["plot", str(bag), "--out", str(tmp_path / "x.png")],
                    ["replay-autopilot", str(bag)]):
        assert cli.main(["bag", *command]) == 2, command
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"{mcap}: damaged chunk at offset {offset}" in err[0], err
    assert not (tmp_path / "x.png").exists()
    assert cli.main(["bag", "info", str(bag)]) == 1
    out = capsys.readouterr().out
    assert "Damaged chunks:    1" in out and f"at offset {offset}:" in out
    assert [d["offset"] for d in bag_info(bag)["damaged_chunks"]] == [offset]

    lost = chunk_messages(original, offset)
    assert cli.main(["bag", "repair", str(bag)]) == 0
    out = capsys.readouterr().out
    assert f"damaged: recovered {len(original_messages) - lost} messages, dropped {lost}, " \
           "1 damaged chunk(s) left out" in out
    repaired = list(BagReader(bag).raw_messages())
    kept = Counter(repaired)
    assert not kept - Counter(original_messages), "repair invented or altered messages"
    assert len(repaired) == len(original_messages) - lost
    assert BagReader(bag).damaged_chunks() == []
    assert cli.main(["bag", "repair", str(bag)]) == 0
    assert "intact, nothing to repair" in capsys.readouterr().out


@pytest.mark.parametrize(("where", "length"), [("inside", 400), ("zstd", 64)],
                         ids=["400-bytes-overwritten", "64-bytes-flipped-in-zstd-data"])
def test_the_player_refuses_a_damaged_chunk_before_publishing_from_it(
        original: Path, original_messages: list, tmp_path: Path, where: str,
        length: int) -> None:
    """The player checks each chunk as the reader does: it publishes every message of the
    chunks before the damaged one, exactly as recorded, then stops with the reader's line."""
    bag, offset = second_chunk_flipped(original, tmp_path / "bag", length)
    sent: list[tuple[str, bytes]] = []
    player = Player(BagReader(bag), PlayOptions(rate=1e6), lambda t, d: sent.append((t, d)))
    with pytest.raises(BagError, match=f"^{mcap_of(bag)}: damaged chunk at offset {offset} "):
        player.run()
    before = chunk_messages(original, chunk_offsets(original)[0][0])
    assert sent == [(topic, data) for topic, _log, _pub, data in original_messages[:before]]


def test_damage_in_the_summary_is_refused_and_repair_rebuilds_it(
        original: Path, original_messages: list, tmp_path: Path) -> None:
    size = mcap_of(original).stat().st_size
    bag = damaged_copy(original, tmp_path / "bag", size - 300, b"\xAA" * 16)
    with pytest.raises(BagError, match=f"^{mcap_of(bag)}: damaged (summary|footer) at offset"):
        BagReader(bag)
    result = repair_bag(bag)
    assert [f.state for f in result.files] == ["damaged"]
    assert list(BagReader(bag).raw_messages()) == original_messages


def test_the_issue_s_example_400_bytes_at_200000(original: Path, tmp_path: Path) -> None:
    size = mcap_of(original).stat().st_size
    at = min(200_000, size - 1000)
    bag = damaged_copy(original, tmp_path / "bag", at, b"\x00" * 400)
    try:
        messages = list(BagReader(bag).raw_messages())
    except BagError as e:
        assert "\n" not in str(e) and str(mcap_of(bag)) in str(e)
    else:
        assert messages == list(BagReader(original).raw_messages())
    assert repair_bag(bag).path == bag
    BagReader(bag)


# --- fuzz ----------------------------------------------------------------------------------

def damage(data: bytes, kind: str, a: int, b: int, payload: bytes) -> bytes:
    """One mutation of the file's bytes: ``overwrite`` payload at a; ``truncate`` at a;
    ``swap`` the blocks [a, a+n) and [b, b+n) with n = len(payload); ``flip`` one bit."""
    n = len(data)
    a %= n
    if kind == "overwrite":
        return data[:a] + payload + data[a + len(payload):]
    if kind == "truncate":
        return data[:a]
    if kind == "flip":
        return data[:a] + bytes([data[a] ^ (1 << (b % 8))]) + data[a + 1:]
    size = max(1, len(payload))
    b %= n
    lo, hi = sorted((a, b))
    if hi < lo + size or hi + size > n:
        return data
    return (data[:lo] + data[hi:hi + size] + data[lo + size:hi] + data[lo:lo + size]
            + data[hi + size:])


def check_damaged_file(bag: Path, original: list[tuple[str, int, int, bytes]]) -> str:
    """The properties, for one damaged bag: returns what happened ("read", "refused",
    "repaired", "unrecoverable")."""
    mcap = mcap_of(bag)
    try:
        reader = BagReader(bag)
        messages = list(reader.raw_messages())
        info = bag_info(bag)
    except BagError as e:
        assert "\n" not in str(e) and str(mcap) in str(e), str(e)
        outcome = "refused"
    else:
        assert messages == original, "read wrong data without an error"
        assert info["damaged_chunks"] == []
        return "read"
    try:
        repair_bag(bag)
    except BagError as e:
        assert "\n" not in str(e) and str(mcap) in str(e), str(e)
        return "unrecoverable"
    repaired = list(BagReader(bag).raw_messages())
    assert not Counter(repaired) - Counter(original), "repair invented or altered messages"
    return outcome.replace("refused", "repaired")


MUTATIONS = st.tuples(st.sampled_from(["overwrite", "truncate", "swap", "flip"]),
                      st.integers(0, 1 << 20), st.integers(0, 1 << 20),
                      st.binary(min_size=1, max_size=512))


@fuzz_settings(40)
@example(mutation=("swap", 11069, 198611, b"\x00\x00\x00\x00"))   # a damaged summary channel
@given(mutation=MUTATIONS)
def test_fuzzed_bags_read_correctly_or_fail_with_one_line(
        original: Path, original_messages: list, tmp_path: Path,
        mutation: tuple[str, int, int, bytes]) -> None:
    target = tmp_path / "fuzzed"
    if target.exists():
        shutil.rmtree(target)
    shutil.copytree(original, target)
    mcap = mcap_of(target)
    mcap.write_bytes(damage(mcap_of(original).read_bytes(), *mutation))
    if mcap.stat().st_size == 0:
        with pytest.raises(BagError, match="empty file"):
            BagReader(target)
        return
    check_damaged_file(target, original_messages)
