"""The docs state the present: each figure in a section a command owns.

Every section a command writes is marked (``<!-- NAME:start -->`` and
``<!-- NAME:end -->``, or ``<!-- NAME -->`` and ``<!-- end of NAME -->``),
whole (one start, one end after it) and names the command that writes it;
no heading reads as a log entry. The summary that opens
``docs/robustness.md`` is what its writer makes of the maps stored in
``docs/data/``.
"""

import json
import re
from pathlib import Path

import pytest

from wbc.app import push_summary
from wbc.app.campaign.report import KEPT_MARKER, robustness_doc
from wbc.exceptions import InvalidConfig

REPO = Path(__file__).resolve().parents[1]
DOCS = sorted((REPO / "docs").glob("*.md")) + [REPO / "README.md"]
#: A command in back quotes.
COMMAND = re.compile(r"`((?:wbc|python) [^`]+)`")


def owned_sections(text: str) -> tuple[dict[str, str], list[str]]:
    """The marked sections of a doc (name -> text), and what is wrong
    with its markers."""
    sections, bad = {}, []
    starts = re.findall(r"<!-- ([^>]+?):start -->", text)
    ends = re.findall(r"<!-- ([^>]+?):end -->", text)
    for name in sorted(set(starts) | set(ends)):
        a, b = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
        if text.count(a) != 1 or text.count(b) != 1:
            bad.append(f"{name}: {text.count(a)} start(s), "
                       f"{text.count(b)} end(s)")
        elif text.index(a) > text.index(b):
            bad.append(f"{name}: its end before its start")
        else:
            sections[name] = text[text.index(a):text.index(b)]
    for name in re.findall(r"<!-- end of ([^>]+?) -->", text):
        a, b = f"<!-- {name} -->", f"<!-- end of {name} -->"
        if text.count(a) != 1 or text.count(b) != 1 or \
                text.index(a) > text.index(b):
            bad.append(f"{name}: not one opening before one end")
        else:
            sections[name] = text[text.index(a):text.index(b)]
    return sections, bad


def test_the_marker_reader_sees_broken_sections():
    ok = "<!-- a:start -->\n`wbc x`\n<!-- a:end -->\n"
    assert owned_sections(ok) == ({"a": "<!-- a:start -->\n`wbc x`\n"},
                                  [])
    assert owned_sections(ok + "<!-- a:end -->")[1] == [
        "a: 1 start(s), 2 end(s)"]
    assert owned_sections("<!-- b:end --><!-- b:start -->")[1] == [
        "b: its end before its start"]
    assert owned_sections("<!-- end of c -->")[1] == [
        "c: not one opening before one end"]


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_each_owned_section_is_whole_and_names_its_command(doc):
    sections, bad = owned_sections(doc.read_text())
    assert not bad, f"{doc.name}: {bad}"
    silent = [n for n, t in sections.items() if not COMMAND.search(t)]
    assert not silent, f"{doc.name}: sections naming no command: {silent}"


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_no_heading_reads_as_a_log_entry(doc):
    """History belongs in git: no heading names an issue, a session, a
    commit or a run."""
    log = re.compile(r"\(issue \d+|\bsession\b|\bcommit\b|\blatest\b|"
                     r"`[0-9a-f]{7,40}`", re.I)
    heads = [h for h in re.findall(r"^#+ .*$", doc.read_text(), re.M)
             if log.search(h)]
    assert not heads, f"{doc.name}: {heads}"


def test_the_robustness_summary_is_the_stored_maps():
    """The table that opens docs/robustness.md is what its writer makes
    of docs/data/ now: regenerating it changes nothing."""
    doc = REPO / "docs" / "robustness.md"
    text = doc.read_text()
    assert text.index(push_summary.START) < 200  # the first screen
    block = text[text.index(push_summary.START) + len(push_summary.START):
                 text.index(push_summary.END)]
    maps = push_summary.load_maps(doc)
    assert {(m["spec"]["robot"], m["spec"]["engine"]) for m in maps} >= {
        ("talos_reduced", "pinocchio"), ("talos_reduced", "mujoco")}
    wanted = push_summary.summary_markdown(
        maps, Path("docs") / "robustness.md")
    assert block.strip() == wanted.strip()


def test_a_summary_cell_is_the_standing_limit_and_the_walking_span():
    doc = REPO / "docs" / "robustness.md"
    (m, *_) = push_summary.load_maps(doc)
    lims = m["limits"]
    fwd = [d for d in lims if d["direction"] == "forward"]
    stand = next(d["survived_up_to"] for d in fwd
                 if d["phase"] == "standing")
    walk = [d["survived_up_to"] for d in fwd if d["phase"] != "standing"]
    assert len(walk) == 4 and None not in walk
    row = next(r for r in push_summary.summary_markdown([m], doc)
               .splitlines() if r.startswith(f"| {m['spec']['robot']} |"))
    assert row.split(" | ")[2] == (
        f"{stand:g} standing, {min(walk):g}-{max(walk):g} walking")


def test_robots_without_a_map_are_said_not_measured(tmp_path):
    text = push_summary.summary_markdown([], tmp_path / "r.md")
    rows = [r for r in text.splitlines() if "not measured" in r]
    assert len(rows) == len(push_summary.ROBOTS) * 2
    assert all("--doc" in r and "--robot" in r for r in rows)


def _stored(tmp_path, robot="talos_reduced", engine="pinocchio"):
    src = REPO / "docs" / "data" / f"push_ihmc_talos_reduced_{engine}.json"
    dst = push_summary.data_path(tmp_path / "r.md", robot, engine)
    dst.parent.mkdir(parents=True, exist_ok=True)
    dst.write_text(src.read_text())
    return dst


def test_the_summary_goes_after_the_title_and_then_stays_in_place(
        tmp_path):
    _stored(tmp_path)
    doc = tmp_path / "r.md"
    doc.write_text("# Title\n\nBody.\n")
    push_summary.write_summary(doc)
    first = doc.read_text()
    assert first.startswith("# Title\n\n" + push_summary.START)
    assert first.rstrip().endswith("Body.")
    assert "| talos_reduced | pinocchio | 0." in first
    push_summary.write_summary(doc)
    assert doc.read_text() == first


def test_the_campaign_report_keeps_the_summary_and_the_other_sections(
        tmp_path):
    _stored(tmp_path)
    doc = tmp_path / "r.md"
    doc.write_text("# Old title\n")
    push_summary.write_summary(doc)
    summary = push_summary.kept_summary(doc.read_text())
    doc.write_text(doc.read_text() + f"\nold campaigns\n\n{KEPT_MARKER}\n\n"
                   "kept section\n")
    robustness_doc([], doc, None, "wbc campaign x.toml --doc r.md")
    text = doc.read_text()
    assert text.index(summary) < text.index("*Generated by `wbc campaign")
    assert "old campaigns" not in text
    assert text.rstrip().endswith(KEPT_MARKER + "\n\nkept section")


def test_a_stored_map_is_replaced_only_if_it_is_one(tmp_path):
    path = _stored(tmp_path)
    push_summary.check_data_path(path)  # a map: may be replaced
    push_summary.check_data_path(tmp_path / "absent.json")
    path.write_text(json.dumps({"command": "something else"}))
    with pytest.raises(InvalidConfig, match=r"wbc push --doc: .*"
                       r"push_ihmc_talos_reduced_pinocchio.json: expected "
                       r"a map wbc push --protocol ihmc stored there"):
        push_summary.check_data_path(path)


def test_each_robot_and_engine_has_its_own_map_section(tmp_path):
    """A map of another robot on the same engine gets its own section;
    re-writing a map replaces only its own."""
    from wbc.app.push_ihmc import write_doc_section

    doc = tmp_path / "r.md"
    doc.write_text(f"# R\n\n{KEPT_MARKER}\n\nafter\n")
    write_doc_section(doc, "talos map", "talos_reduced", "pinocchio",
                      KEPT_MARKER)
    write_doc_section(doc, "g1 map", "g1", "pinocchio", KEPT_MARKER)
    write_doc_section(doc, "talos map 2", "talos_reduced", "pinocchio",
                      KEPT_MARKER)
    sections, bad = owned_sections(doc.read_text())
    assert not bad
    assert sections == {
        "push-ihmc:talos_reduced:pinocchio":
            "<!-- push-ihmc:talos_reduced:pinocchio:start -->\ntalos map 2\n",
        "push-ihmc:g1:pinocchio":
            "<!-- push-ihmc:g1:pinocchio:start -->\ng1 map\n"}
    assert doc.read_text().rstrip().endswith("after")
