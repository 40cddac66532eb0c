"""Where a command may write: the one rule of every output.

A command writes its files into a folder (``--out``) that it claims with
:func:`claim_output` before anything runs. The claim succeeds for:

- a folder that does not exist yet, or an empty one;
- an earlier output of the same command, recognised by the marker file
  :data:`MARKER` it left there (the command and the files it wrote), or,
  for an output written before markers existed, by its own files
  (:attr:`Kind.legacy`): only with ``force`` (``--force``), and then only
  the files that output wrote are removed or overwritten; the outputs of
  ``wbc push`` and ``wbc campaign`` are resumed instead (their trials
  done are skipped), and the folder of ``wbc report`` holds its runs,
  each one claimed as a walk's;
- a run folder of ``wbc walk``, for the certificate of ``wbc certify``.

Anything else is refused with one line before anything runs: a folder
holding files wbc did not write, an output of another command, a file,
the current folder, one of its parents, the home folder and the root. A
file of the user's in an output folder is never removed or overwritten.

A Markdown file a command rewrites (``--doc``) is claimed with
:func:`claim_doc`: it is new, or holds one of that command's own markers.
A robot description that ``wbc robots new`` writes is claimed with
:func:`claim_description`: an existing one is replaced only with
``force``, and one edited since (or not written by it) is then kept as a
backup.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from ..exceptions import InvalidConfig

#: The marker file of an output folder (JSON: :data:`FORMAT`, the
#: outputs written there and their files).
MARKER = ".wbc-output.json"
#: The marker's ``format`` value.
FORMAT = "wbc-output"


@dataclass(frozen=True)
class Kind:
    """What one command writes into an output folder.

    Attributes:
        command: The command, as messages name it.
        legacy: File patterns (globs relative to the folder) of an output
            of this kind written before markers existed; any one matching
            recognises it.
        resumes: An earlier output is continued (no ``force`` needed).
        clears: ``force`` removes the earlier output's files first (else
            they are overwritten by name).
        hosts: Kinds of output whose folder this output may join.
    """

    command: str
    legacy: tuple[str, ...] = ()
    resumes: bool = False
    clears: bool = True
    hosts: tuple[str, ...] = ()


#: The output kinds, by name.
KINDS: dict[str, Kind] = {
    "walk": Kind("wbc walk", ("run.json",)),
    "certificate": Kind("wbc certify", ("certificate.json",),
                        hosts=("walk",)),
    "paper": Kind("wbc paper", ("paper.npz",)),
    "push": Kind("wbc push", ("push.json",), resumes=True),
    "campaign": Kind("wbc campaign", ("scale.json", "*/campaign.json"),
                     resumes=True),
    "experiments": Kind("wbc certify --experiments", ("walk_a/run.json",),
                        clears=False),
    # a report's folder holds its runs, each claimed as a walk's
    "report": Kind("wbc report", ("*/run.json", "*/*/run.json",
                                  "*/*/*/run.json"), resumes=True),
    "bench": Kind("wbc bench", ("bench.json",)),
    "compare": Kind("python -m benchmarks.compare", ("compare.json",)),
    "campaign_rate": Kind("python -m benchmarks.campaign_rate",
                          ("campaign_rate.json",)),
    "velocity": Kind("python -m benchmarks.velocity", ("velocity.md",)),
    "worst_tick": Kind("python -m benchmarks.worst_tick",
                       ("worst_tick.json",)),
}


def _refuse(option: str, given: str, text: str) -> InvalidConfig:
    return InvalidConfig(f"{option} {given}: {text}" if given
                         else f"{option}: {text}")


def _check_place(out: Path, option: str, kind: str) -> None:
    """Refuse the root, the home folder, the current folder, its parents."""
    here = Path.cwd().resolve()
    place = out.resolve()
    if place == Path(place.anchor):
        name = "the root folder"
    elif place == Path.home().resolve():
        name = "the home folder"
    elif place == here:
        name = "the current folder"
    elif place in here.parents:
        name = f"{place}, a parent of the current folder"
    else:
        return
    raise _refuse(option, str(out), f"refusing {name}: "
                  f"{KINDS[kind].command} writes into a folder of its own "
                  f"(a new one, e.g. {option} out/{kind})")


def check_writable(out: Path, option: str, *, file: bool = False) -> None:
    """Refuse a path through a file, or a place that cannot be written.

    The nearest existing parent must be a writable folder, which a folder
    made and removed there proves.

    Args:
        out: The folder (or with ``file``, the file) to be written.
        option: How messages name it (e.g. ``--out``).
        file: ``out`` is a file: its parent is checked.

    Raises:
        InvalidConfig: An empty name, a file in the path, or a place that
            cannot be written.
    """
    text = str(out)
    if not text.strip():
        raise _refuse(option, "", f"expected a {'file' if file else 'folder'}"
                      f" name, got {text!r}")
    base = out.parent if file else out
    while not base.exists():
        if base.parent == base:
            break
        base = base.parent
    if not base.is_dir():
        raise _refuse(option, text, f"expected a folder path, but {base} "
                      "is a file")
    probe = base / f".wbc-probe-{uuid.uuid4().hex[:12]}"
    try:
        probe.mkdir()
        probe.rmdir()
    except OSError as exc:
        raise _refuse(option, text, f"{base} cannot be written "
                      f"({exc.strerror or exc})") from None


def _files(folder: Path) -> dict[str, tuple[int, int]]:
    """Files under ``folder`` (markers excluded): relative path -> stat."""
    out: dict[str, tuple[int, int]] = {}
    for root, _, names in os.walk(folder):
        for name in names:
            if name == MARKER:
                continue
            p = Path(root) / name
            with contextlib.suppress(OSError):
                st = p.stat()
                out[p.relative_to(folder).as_posix()] = (st.st_size,
                                                         st.st_mtime_ns)
    return out


def read_marker(folder: Path) -> dict[str, dict] | None:
    """The outputs a folder's marker lists (kind -> entry), or None.

    None when the folder has no readable marker of :data:`FORMAT`.
    """
    path = folder / MARKER
    try:
        meta = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT \
            or not isinstance(meta.get("outputs"), dict):
        return None
    return {k: v for k, v in meta["outputs"].items()
            if isinstance(v, dict) and k in KINDS}


def _legacy_kind(folder: Path) -> str | None:
    """The kind of an output written before markers, or None."""
    for name, kind in KINDS.items():
        if any(next(folder.glob(p), None) is not None for p in kind.legacy):
            return name
    return None


def _write_marker(folder: Path, outputs: dict[str, dict]) -> None:
    meta = {"format": FORMAT, "version": 1, "outputs": outputs}
    tmp = folder / f"{MARKER}.{uuid.uuid4().hex[:12]}.tmp"
    tmp.write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, folder / MARKER)


def _names(entries: list[str], n: int = 3) -> str:
    shown = ", ".join(sorted(entries)[:n])
    more = len(entries) - n
    return shown + (f" and {more} more" if more > 0 else "")


@dataclass
class Output:
    """A claimed output folder (see :func:`claim_output`).

    Attributes:
        path: The folder.
        kind: The output's kind (a key of :data:`KINDS`).
        earlier: What the folder holds of this kind: ``""`` (nothing),
            ``"marked"`` (an earlier output with its marker) or
            ``"legacy"`` (one written before markers).
        force: Whether the earlier output may be replaced.
    """

    path: Path
    kind: str
    earlier: str = ""
    force: bool = False
    _outputs: dict[str, dict] = field(default_factory=dict, repr=False)

    @property
    def replaces(self) -> bool:
        """Whether this output replaces an earlier one of its kind."""
        return bool(self.earlier) and not KINDS[self.kind].resumes

    def _cleared(self) -> list[str]:
        """Files of the earlier output to remove before writing."""
        if not (self.replaces and KINDS[self.kind].clears):
            return []
        # this kind's files, and those of the outputs it hosts (e.g. the
        # certificate of a replaced run)
        kinds = [self.kind] + [k for k, v in KINDS.items()
                               if self.kind in v.hosts]
        return [f for k in kinds for f in
                self._outputs.get(k, {}).get("files", [])]

    @contextlib.contextmanager
    def open(self) -> Iterator[Path]:
        """Create the folder and record what the block writes in it.

        The earlier output's files are removed first when it is replaced
        (with ``force``: only the files its marker lists); the marker then
        names this output, and at the end (also on an exception) every
        file the block created or changed.

        Yields:
            The folder.
        """
        folder = self.path
        folder.mkdir(parents=True, exist_ok=True)
        outputs = read_marker(folder) or {}
        self._outputs = outputs
        for rel in self._cleared():
            p = folder / rel
            with contextlib.suppress(FileNotFoundError, IsADirectoryError):
                p.unlink()
            _remove_empty_parents(p.parent, folder)
        for k in [self.kind] + [k for k, v in KINDS.items()
                                if self.kind in v.hosts]:
            if self.replaces and KINDS[self.kind].clears:
                outputs.pop(k, None)
        own = set(outputs.get(self.kind, {}).get("files", []))
        others = {f for k, v in outputs.items() if k != self.kind
                  for f in v.get("files", [])}
        before = _files(folder)
        entry = {"command": KINDS[self.kind].command,
                 "files": sorted(f for f in own if f in before)}
        outputs[self.kind] = entry
        _write_marker(folder, outputs)
        try:
            yield folder
        finally:
            now = _files(folder)
            entry["files"] = sorted(
                f for f, st in now.items()
                if f in own or f not in before
                or (st != before[f] and f not in others))
            with contextlib.suppress(OSError):
                _write_marker(folder, outputs)


def _remove_empty_parents(folder: Path, top: Path) -> None:
    """Remove ``folder`` and its parents below ``top`` while empty."""
    while folder != top and top in folder.parents:
        try:
            folder.rmdir()
        except OSError:
            return
        folder = folder.parent


def claim_output(path: str | Path, kind: str, *, force: bool = False,
                 option: str = "--out") -> Output:
    """Check, before anything runs, that ``path`` may receive ``kind``.

    Nothing is created (see :meth:`Output.open`).

    Args:
        path: The output folder.
        kind: What is written there (a key of :data:`KINDS`).
        force: Replace an earlier output of the same kind.
        option: How messages name the folder (e.g. ``--out``).

    Returns:
        The claimed folder.

    Raises:
        InvalidConfig: The module's refusals, each one line naming
            ``option`` and the folder.
    """
    spec = KINDS[kind]
    out = Path(path)
    text = str(path)
    if not text.strip():
        raise _refuse(option, "", f"expected a folder name, got {text!r}")
    _check_place(out, option, kind)
    if out.exists() and not out.is_dir():
        raise _refuse(option, text, "expected a folder, got an existing "
                      "file")
    check_writable(out, option)
    entries = [p.name for p in out.iterdir()] if out.is_dir() else []
    if not entries:
        return Output(out, kind, force=force)
    outputs = read_marker(out)
    legacy = _legacy_kind(out) if outputs is None else None
    found = set(outputs) if outputs is not None else (
        {legacy} if legacy else set())
    if not found:
        raise _refuse(option, text, f"holds files wbc did not write "
                      f"({_names(entries)}); give a new or empty folder")
    if kind in found:
        earlier = "marked" if outputs is not None else "legacy"
        if not (spec.resumes or force):
            raise _refuse(option, text, f"holds an earlier {spec.command} "
                          f"output; give --force to replace it (only the "
                          f"files {spec.command} wrote there), or a new "
                          "folder")
        return Output(out, kind, earlier, force)
    if found & set(spec.hosts):
        return Output(out, kind, force=force)
    names = " and ".join(sorted(KINDS[k].command for k in found))
    raise _refuse(option, text, f"holds a {names} output, not a "
                  f"{spec.command} one; give another folder")


def claim_doc(path: str | Path, markers: tuple[str, ...], command: str,
              *, option: str = "--doc",
              figures: tuple[str, ...] = ()) -> Path:
    """Check, before anything runs, that a Markdown file may be written.

    Args:
        path: The file.
        markers: Text a file this command wrote holds (any one).
        command: The command, as the message names it.
        option: How messages name the file.
        figures: Figure files written into ``img/`` beside the file: a new
            file's figures may not overwrite existing files.

    Returns:
        The file as a path.

    Raises:
        InvalidConfig: A folder, a path through a file, a place that
            cannot be written, an existing file without the markers, or a
            new file whose figures would overwrite files.
    """
    doc = Path(path)
    text = str(path)
    check_writable(doc, option, file=True)
    if doc.is_dir():
        raise _refuse(option, text, "expected a Markdown file, got a "
                      "folder")
    if doc.exists():
        try:
            old = doc.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise _refuse(option, text, f"cannot be read ({exc})") from None
        if not any(m in old for m in markers):
            raise _refuse(option, text, f"not a file {command} wrote (no "
                          f"{markers[0]!r} in it); give a new file or one "
                          f"{command} wrote")
        return doc
    taken = [f for f in figures if (doc.parent / "img" / f).exists()]
    if taken:
        raise _refuse(option, text, f"a new file whose figures would "
                      f"overwrite {_names(taken)} in "
                      f"{doc.parent / 'img'}; give a file in another "
                      "folder")
    return doc


#: The first line of a description ``wbc robots new`` wrote: the digest
#: of the rest, so that an edit shows.
STAMP = "# wbc robots new: sha256 "


def stamped(text: str) -> str:
    """``text`` with :data:`STAMP` and its digest as its first line."""
    body = text if text.endswith("\n") else text + "\n"
    digest = hashlib.sha256(body.encode()).hexdigest()
    return f"{STAMP}{digest} (edits change it)\n{body}"


def edited(text: str) -> bool:
    """Whether a description was edited since ``wbc robots new`` wrote it.

    A file without the stamp was not written by it: edited.
    """
    first, _, body = text.partition("\n")
    if not first.startswith(STAMP):
        return True
    digest = first[len(STAMP):].split()[0] if first[len(STAMP):] else ""
    return hashlib.sha256(body.encode()).hexdigest() != digest


def claim_description(folder: str | Path, name: str, *,
                      force: bool = False, option: str = "--out") -> Path:
    """Check, before anything runs, that ``folder/name.toml`` may be written.

    Args:
        folder: The folder of the description (made if missing).
        name: The description name.
        force: Write over an existing description (an edited one is then
            kept as a backup, see :func:`keep_backup`).
        option: How messages name the folder.

    Returns:
        The description's path.

    Raises:
        InvalidConfig: A file in the folder's place or path, a place that
            cannot be written, or an existing description without
            ``force``.
    """
    out = Path(folder)
    if out.exists() and not out.is_dir():
        raise _refuse(option, str(folder), "expected a folder, got an "
                      "existing file")
    check_writable(out, option)
    path = out / f"{name}.toml"
    if path.is_dir():
        raise _refuse(option, str(folder), f"{path.name} is a folder")
    if path.exists() and not force:
        try:
            changed = edited(path.read_text())
        except (OSError, UnicodeDecodeError):
            changed = True
        why = ("edited since wbc robots new wrote it, or not written by "
               "it" if changed else "written by an earlier wbc robots new")
        raise _refuse(option, str(folder), f"{path.name} exists ({why}); "
                      "give --name another name, or --force to write it "
                      + ("again (the edited file kept as a backup)"
                         if changed else "again"))
    return path


def keep_backup(path: Path) -> Path | None:
    """Move an edited description aside before it is written again.

    Returns:
        The backup's path (``NAME.toml.~N~``, the first N free), or None
        when there is nothing to keep (no file, or an unedited one).
    """
    if not path.exists():
        return None
    try:
        changed = edited(path.read_text())
    except (OSError, UnicodeDecodeError):
        changed = True
    if not changed:
        return None
    n = 1
    while (path.with_name(f"{path.name}.~{n}~")).exists():
        n += 1
    backup = path.with_name(f"{path.name}.~{n}~")
    os.replace(path, backup)
    return backup
