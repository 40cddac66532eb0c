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
    assert row.split(" | ")[2] == push_summary.state_of(m) == "true"
    assert row.split(" | ")[3] == (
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
    assert "| talos_reduced | pinocchio | true | 0." in first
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
    re-writing a map replaces only its own; a map on the estimate goes
    after the true-state map of its robot and engine."""
    write = push_summary.write_section
    doc = tmp_path / "r.md"
    doc.write_text(f"# R\n\n{KEPT_MARKER}\n\nafter\n")
    write(doc, "talos map", "talos_reduced", "pinocchio", "true",
          KEPT_MARKER)
    write(doc, "g1 map", "g1", "pinocchio", "true", KEPT_MARKER)
    write(doc, "talos map 2", "talos_reduced", "pinocchio", "true",
          KEPT_MARKER)
    write(doc, "talos estimated", "talos_reduced", "pinocchio",
          "estimated", KEPT_MARKER)
    text = doc.read_text()
    sections, bad = owned_sections(text)
    assert not bad
    assert sections == {
        "push-ihmc:talos_reduced:pinocchio":
            "<!-- push-ihmc:talos_reduced:pinocchio:start -->\ntalos map 2\n",
        "push-ihmc:talos_reduced:pinocchio:estimated":
            "<!-- push-ihmc:talos_reduced:pinocchio:estimated:start -->\n"
            "talos estimated\n",
        "push-ihmc:g1:pinocchio":
            "<!-- push-ihmc:g1:pinocchio:start -->\ng1 map\n"}
    assert text.index("talos map 2") < text.index("talos estimated") \
        < text.index("g1 map")
    assert text.rstrip().endswith("after")


def test_the_true_state_names_are_those_of_the_stored_maps():
    """The stored true-state maps keep their file and section names; the
    estimate's carry its name."""
    doc = REPO / "docs" / "robustness.md"
    text = doc.read_text()
    for engine in ("pinocchio", "mujoco"):
        assert push_summary.data_path(doc, "talos_reduced", engine) \
            .is_file()
        name = push_summary.section_name("talos_reduced", engine)
        assert f"<!-- {name}:start -->\n## " + push_summary.section_title(
            "talos_reduced", engine) + "\n" in text
    assert push_summary.section_name(
        "g1", "mujoco", "estimated") == "push-ihmc:g1:mujoco:estimated"
    assert push_summary.section_title("g1", "mujoco", "estimated") \
        .endswith(", mujoco plant, estimated state")


def _cell(phase, direction, ok, bad, target=0.3):
    return {"phase": phase, "direction": direction, "survived_up_to": ok,
            "failed_at": bad, "done": True, "target": target, "tilted": []}


def _map(state, cells, engine="pinocchio"):
    return {"command": f"wbc push --protocol ihmc --plant {engine} "
            f"--state {state}", "state_source": state,
            "spec": {"robot": "talos_reduced", "engine": engine,
                     "state": state, "delta_v_step": 0.1,
                     "max_delta_v": 0.9}, "limits": cells}


def _pair():
    true = _map("true", [
        _cell("swing-20", "forward", 0.6, 0.7),
        _cell("swing-20", "inward", 0.3, 0.4),
        _cell("standing", "forward", None, 0.1),
        _cell("standing", "inward", 0.9, None)])
    est = _map("estimated", [
        _cell("swing-20", "forward", 0.4, 0.5),
        _cell("swing-20", "inward", 0.4, 0.5),
        _cell("standing", "forward", 0.1, 0.2),
        _cell("standing", "inward", 0.6, 0.7)])
    return true, est


def test_the_comparison_is_cell_by_cell_within_the_tolerance():
    true, est = _pair()
    rows = push_summary.compare(true, est)
    got = {(r["phase"], r["direction"]): (r["true"], r["other"],
                                          r["difference"], r["within"])
           for r in rows}
    assert got == {
        ("swing-20", "forward"): (0.6, 0.4, -0.2, False),
        ("swing-20", "inward"): (0.3, 0.4, 0.1, True),
        ("standing", "forward"): (0.0, 0.1, 0.1, True),  # lowest fell
        ("standing", "inward"): (0.9, 0.6, -0.3, False)}
    assert [r["phase"] for r in rows] == ["swing-20"] * 2 + ["standing"] * 2
    text = push_summary.comparison_markdown(true, est, "docs/r.md")
    assert "| 20 % of swing | 0.6 / 0.4 (-0.2) | 0.3 / 0.4 (+0.1) |" in text
    assert "| standing | < 0.1 / 0.1 (+0.1) | >= 0.9 / 0.6 (-0.3) |" in text
    assert ("Within 0.1 m/s of the true-state map: 2 of 4 cells. Missed: "
            "20 % of swing forward 0.6 / 0.4 (-0.2); standing inward "
            ">= 0.9 / 0.6 (-0.3).") in text
    assert "IHMC targets met: 3 of 4 on the true state, 3 of 4 on the " \
        "estimated state." in text
    assert "`docs/data/push_ihmc_talos_reduced_pinocchio_estimated.json`" \
        in text


def test_a_cell_in_one_map_only_is_not_counted():
    true, est = _pair()
    est["limits"] = est["limits"][:3]
    rows = push_summary.compare(true, est)
    assert rows[-1]["other"] is None and rows[-1]["difference"] is None
    assert "2 of 3 cells (1 in one map only)" in \
        push_summary.comparison_markdown(true, est, "r.md")


def test_each_map_on_the_estimate_is_compared_after_its_section(tmp_path):
    """The comparison follows the map on the estimate, is rewritten in
    place, and is written only where the true-state map is stored."""
    doc = tmp_path / "r.md"
    doc.write_text(f"# R\n\n{KEPT_MARKER}\n\nafter\n")
    true, est = _pair()
    mj = _map("estimated", est["limits"], engine="mujoco")
    for m in (true, est, mj):
        path = push_summary.data_path(doc, "talos_reduced",
                                      m["spec"]["engine"], m["state_source"])
        path.parent.mkdir(exist_ok=True)
        path.write_text(json.dumps(m))
        push_summary.write_section(doc, f"map {m['command']}",
                                   "talos_reduced", m["spec"]["engine"],
                                   m["state_source"], KEPT_MARKER)
    assert push_summary.write_comparisons(doc, KEPT_MARKER) == [doc]
    first = doc.read_text()
    sections, bad = owned_sections(first)
    assert not bad
    name = "push-ihmc:talos_reduced:pinocchio:estimated"
    assert sections[f"{name}:compared"].endswith(
        push_summary.comparison_markdown(true, est, doc))
    assert first.index(f"<!-- {name}:end -->") < first.index(
        f"<!-- {name}:compared:start -->")
    assert not any("mujoco" in s and "compared" in s for s in sections)
    push_summary.write_comparisons(doc, KEPT_MARKER)
    assert doc.read_text() == first
