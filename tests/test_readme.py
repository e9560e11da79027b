"""Every example in the README and in the guides (docs/guides/*.md, in the site's order: docs/index.md's
toctrees) runs as written: their Python blocks, and their shell commands in order.  The shell commands run
section by section (``#``, ``##`` and ``###`` headings), each section in its own scratch directory, so that xdist
spreads them over its workers; sections that read what another wrote (``-o cycle`` in one, ``cycle/...`` in the
next, in another guide maybe) or that run a command another runs (the README's example of a guide's) run as one
session, in that order, and a command a session has run already is not run again: its output stands for it (the
commands are deterministic).  Not run here: the installs (the suite runs inside one), the test command itself,
the benchmarks (tests/test_benchmarks.py runs each in its short mode), the docs' build (tests/test_docs.py
builds them), the commands that need a running Dask cluster (tests/test_sweep.py starts one and runs the same
study through it) and the guides of :data:`OWN_TEST`, whose walk-throughs need services their own tests start.

**Printed figures.** An output block right after a marker ``<!-- checked: within 0.5 % -->`` is what the ``sh``
block before it prints (its commands' stdout, then stderr), checked figure by figure: each of its lines (but
``...``, which stands for lines left out) is a line of that output, in order, with the same words and every number
within the marker's relative tolerance or one unit of its last digit (:func:`compare`; the numbers :data:`VOLATILE`
matches, computing and wall times and file sizes, are not compared). When the model changes what a command prints,
regenerate the blocks from the commands (only the marked blocks change, their ``...`` kept), in the README and
the guides alike::

    python3 tests/test_readme.py --update [HEADING ...]      # every marked block, or those of sections named so
"""

import csv
import json
import math
import re
import shlex
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
GUIDES = ROOT / "docs" / "guides"
#: The site's front page, whose toctrees list the guides in their order.
INDEX = ROOT / "docs" / "index.md"
#: Guides whose walk-through another test runs (openssl, Mosquitto with TLS, OPC UA with certificates).
OWN_TEST = {"guidance-security.md": "tests/test_guide_secure.py"}
SKIP = ("pytest", "benchmarks/", "--scheduler-file", "dask scheduler", "dask worker", "-m sphinx")
#: The marker of a checked output block and its tolerance (percent of each figure).
MARKER = re.compile(r"<!-- checked: within ([0-9.]+) % -->\n")
#: A number in printed text: not a part of a name (T3, transverse-72, e84b735d), a sign only where one can stand.
NUMBER = re.compile(r"(?<![^\s(\[=,:/])-?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?(?![\w])")
#: Figures that differ from run to run, not compared: computing and wall times, a file's size.
VOLATILE = (re.compile(r"\((\S+) s computing\)"), re.compile(r"wall (\S+) s"), re.compile(r"compute (\S+) s in all"),
            re.compile(r"(\S+) MB\)"), re.compile(r"(\S+) x real time"))


@dataclass(frozen=True)
class Check:
    """An output block to check: its text, where it lies in its document (``path``, ``span``), the tolerance
    (fraction)."""

    text: str
    span: tuple[int, int]
    rel: float
    path: Path = README


def listed_guides() -> list[str]:
    """The guides' file names in the site's order (docs/index.md's toctrees)."""
    return [f"{name}.md" for name in re.findall(r"^guides/([\w.-]+)$", INDEX.read_text(encoding="utf-8"), flags=re.M)]


def documents() -> list[Path]:
    """The README, then every guide in the site's order but those of :data:`OWN_TEST`."""
    return [README] + [GUIDES / name for name in listed_guides() if name not in OWN_TEST]


def blocks(lang: str, path: Path | None = None) -> list[str]:
    """The ``lang`` blocks of a document, or of every document (:func:`documents`) in order."""
    paths = documents() if path is None else [path]
    return [b for p in paths for b in re.findall(rf"```{lang}\n(.*?)```", p.read_text(encoding="utf-8"), flags=re.S)]


def _commands(block: str) -> list[str]:
    out = []
    for line in block.splitlines():
        line = re.sub(r"\s+#.*$", "", line).strip()
        if not line or line.startswith("#") or any(s in line for s in SKIP):
            continue
        out.append(line.split("&&")[-1].strip())
    return out


def section_blocks(path: Path | None = None, text: str | None = None
                   ) -> list[tuple[str, list[tuple[list[str], Check | None]]]]:
    """The shell blocks by section: [(name, [(commands, check of the output block after it or None), ...]),
    ...] in the order of the document ``path`` (its ``text``), or of every document; a section's name is its
    document's stem and its heading.  Blocks with no command left (installs, tests) are dropped."""
    if path is None:
        return [s for p in documents() for s in section_blocks(p)]
    text = path.read_text(encoding="utf-8") if text is None else text
    out: list[tuple[str, list]] = [(f"{path.stem}:", [])]
    fence = re.compile(r"^```(\w*)\n(.*?)^```$", flags=re.S | re.M)
    heading = re.compile(r"^#{1,3} (.*)$", flags=re.M)
    events = sorted([(m.start(), "h", m) for m in heading.finditer(text)]
                    + [(m.start(), "b", m) for m in fence.finditer(text)], key=lambda e: e[0])
    last_sh = None
    for _, kind, m in events:
        if kind == "h":
            out.append((f"{path.stem}: {m.group(1).strip()}", []))
            last_sh = None
        elif m.group(1) == "sh":
            cmds = _commands(m.group(2))
            last_sh = [cmds, None] if cmds else None
            if last_sh:
                out[-1][1].append(last_sh)
        elif m.group(1) == "" and last_sh is not None:
            marker = MARKER.search(text, max(0, m.start() - 80), m.start())
            if marker is not None and marker.end() == m.start():
                last_sh[1] = Check(m.group(2), (m.start(2), m.end(2)), float(marker.group(1)) / 100, path)
            last_sh = None
        else:
            last_sh = None
    return [(h, [(c, k) for c, k in items]) for h, items in out if items]


def section_commands() -> list[tuple[str, list[str]]]:
    """The shell commands by section: [(name, [command, ...]), ...], in the documents' order."""
    return [(h, [c for cmds, _ in items for c in cmds]) for h, items in section_blocks()]


def commands() -> list[str]:
    return [line for _, lines in section_commands() for line in lines]


def _written(line: str) -> set[str]:
    """The first path component of what a command writes (``-o X``, ``--out X``)."""
    argv = shlex.split(line)
    return {Path(argv[i + 1]).parts[0] for i, a in enumerate(argv[:-1]) if a in ("-o", "--out")}


def _read(line: str) -> set[str]:
    return {Path(a).parts[0] for a in shlex.split(line) if "/" in a and not a.startswith("-")}


def _key(line: str) -> tuple[str, ...]:
    """A command as its words: the same command however it is spaced."""
    return tuple(shlex.split(line))


def session_blocks() -> list[tuple[str, list[tuple[list[str], Check | None]]]]:
    """Sections joined where one reads what an earlier one wrote or runs a command an earlier one runs, each a
    (name, blocks) in the documents' order."""
    groups: list[tuple[list[str], list, set[str], set]] = []   # (headings, blocks, what they write, commands)
    for heading, items in section_blocks():
        lines = [c for cmds, _ in items for c in cmds]
        reads, keys = set().union(*map(_read, lines)), set(map(_key, lines))
        into = next((g for g in groups if g[2] & reads or g[3] & keys), None)
        if into is None:
            into = ([], [], set(), set())
            groups.append(into)
        into[0].append(heading)
        into[1].extend(items)
        into[2].update(*map(_written, lines))
        into[3].update(keys)
    return [(" + ".join(h), b) for h, b, _, _ in groups]


def sessions() -> list[tuple[str, list[str]]]:
    """The sessions (:func:`session_blocks`), each a (name, commands) in the documents' order."""
    return [(name, [c for cmds, _ in items for c in cmds]) for name, items in session_blocks()]


def _skeleton(line: str) -> str:
    """A line's words: its numbers as ``#``, its runs of spaces as one."""
    return " ".join(NUMBER.sub("#", line).split())


def _volatile(line: str) -> set[int]:
    """The indexes (among the line's numbers) of those :data:`VOLATILE` matches."""
    spans = [m.span(1) for v in VOLATILE for m in v.finditer(line)]
    return {i for i, m in enumerate(NUMBER.finditer(line)) if any(a <= m.start() < b for a, b in spans)}


def _last_digit(number: str) -> float:
    """One unit of a number's last digit as shown (``0.008``: 0.001; ``1603``: 1; ``1.2e+04``: 1000)."""
    mantissa, _, exponent = number.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (int(exponent or 0) - decimals)


def compare(expected: str, printed: str, rel: float) -> tuple[list[str], list[str]]:
    """``(problems, regenerated lines)`` of an output block against what was printed: each line of it but
    ``...`` is the next printed line with its words (:func:`_skeleton`), every number within ``rel`` of the
    printed one (relatively, or within one unit of its last digit shown: ``0.008`` and ``0.000``; those
    :func:`_volatile` not compared).  A problem says what differs."""
    lines = printed.splitlines()
    problems, new, at = [], [], 0
    for want in expected.splitlines():
        if want.strip() in ("...", ""):
            new.append(want)
            continue
        key = _skeleton(want)
        k = next((i for i in range(at, len(lines)) if _skeleton(lines[i]) == key), None)
        if k is None:
            problems.append(f"not printed (in this order, with these words): {want.strip()}")
            new.append(want)
            continue
        at = k + 1
        new.append(lines[k])
        skip = _volatile(want)
        for i, (a, b) in enumerate(zip(NUMBER.findall(want), NUMBER.findall(lines[k]))):
            if i not in skip and not math.isclose(float(a), float(b), rel_tol=rel, abs_tol=_last_digit(a)):
                problems.append(f"{a} shown, {b} printed (beyond {100 * rel:g} %): {lines[k].strip()}")
    return problems, new


def run_command(line: str, cwd: Path) -> subprocess.CompletedProcess:
    argv = shlex.split(line)
    if argv[0] == "roadheader":
        argv = [sys.executable, "-m", "roadheader"] + argv[1:]
    elif argv[:3] == ["python3", "-m", "roadheader"]:
        argv = [sys.executable] + argv[1:]
    else:
        raise ValueError(f"example command not understood: {line}")
    return subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=600)


def run_session(name: str, items, cwd: Path, ran: dict[tuple[str, ...], list[str]] | None = None):
    """Run a session's blocks in ``cwd``, each command once (a command run already, or given in ``ran``: its
    output again); yields ``(check, printed)`` for each checked block.  ``ran`` is filled with every command's
    ``[stdout, stderr]``."""
    ran = {} if ran is None else ran
    for cmds, check in items:
        printed = []
        for line in cmds:
            if _key(line) not in ran:
                done = run_command(line, cwd)
                assert done.returncode == 0, f"{name}: {line}\n{done.stderr}"
                ran[_key(line)] = [done.stdout, done.stderr]
            printed += ran[_key(line)]
        if check is not None:
            yield check, "\n".join(printed)


def test_the_docs_have_examples():
    assert len(blocks("python")) >= 3 and len(commands()) >= 18 and len(blocks("sh", README)) >= 5


def test_every_guide_is_in_the_site_and_its_examples_are_run():
    """Every docs/guides/*.md is in docs/index.md's toctrees (so in :func:`documents`, or run by its own test)."""
    assert sorted(listed_guides()) == sorted(p.name for p in GUIDES.glob("*.md"))
    assert all((ROOT / test).exists() and name in listed_guides() for name, test in OWN_TEST.items())


@pytest.mark.parametrize("path", [p for p in documents() if blocks("python", p)], ids=lambda p: p.stem)
def test_python_examples(tmp_path, monkeypatch, path):
    """Each Python block of a document runs, in a fresh namespace, in a scratch directory (one per document)."""
    monkeypatch.chdir(tmp_path)
    for code in blocks("python", path):
        exec(compile(code, str(path.relative_to(ROOT)), "exec"), {})


def test_the_sessions_join_a_section_to_the_one_whose_output_it_reads():
    joined = dict(sessions())
    assert sum(len(c) for c in joined.values()) == len(commands())
    loads = next(c for name, c in joined.items() if "What cutting costs" in name)
    assert any(line.startswith("roadheader dynamics") and "cycle/" in line for line in loads)


#: The session whose run tests/test_cli.py checks too (the coverage and plan commands' output and files): it runs
#: once for both (:func:`shared_session`).
SHARED = "plan: From a design section"


def shared_session(shared_dir: Path, heading: str = SHARED) -> tuple[Path, dict[tuple[str, ...], list[str]]]:
    """The session whose name holds ``heading``, run once in this pytest session for every test (and xdist
    worker) that asks (conftest's ``once``): the directory it ran in and each command's ``[stdout, stderr]``."""
    from conftest import once

    name, items = next((n, i) for n, i in session_blocks() if heading in n)

    def make(path: Path) -> None:
        ran: dict[tuple[str, ...], list[str]] = {}
        for _ in run_session(name, items, path, ran):
            pass
        (path / ".ran.json").write_text(json.dumps([[list(k), v] for k, v in ran.items()]))

    path = once(shared_dir, "session-" + re.sub(r"\W+", "-", heading), make)
    return path, {tuple(k): v for k, v in json.loads((path / ".ran.json").read_text())}


@pytest.mark.slow
@pytest.mark.parametrize("name, items", session_blocks(), ids=[name[:40] for name, _ in session_blocks()])
def test_shell_examples_in_order(tmp_path, shared_dir, name, items):
    """Every command runs; every checked output block is what its commands print (module docstring)."""
    problems = []
    ran = shared_session(shared_dir)[1] if SHARED in name else None
    for check, printed in run_session(name, items, tmp_path, ran):
        problems += compare(check.text, printed, check.rel)[0]
    assert not problems, (f"{name}: the docs show what the commands no longer print "
                          "(python3 tests/test_readme.py --update regenerates the blocks):\n" + "\n".join(problems))


def test_the_dynamics_figures_are_checked():
    """The inverse-dynamics section's output blocks are marked, so that its figures cannot go stale."""
    name, items = next((h, i) for h, i in section_blocks() if h.startswith("dynamics: What the actuators must supply"))
    assert any(check is not None and "F_Y:" in check.text for _, check in items)


def test_the_check_compares_figures_within_the_tolerance_and_words_exactly():
    shown = "  F_Y: 1669.095 kN at t = 21.084 s (gravity 269.698)\n  ...\n  T3: 108.990 kN m\n"
    printed = ("dynamics of 30001 states (0.208 s computing)\n  F_Y: 1603.452 kN at t = 20.666 s (gravity 268.769)\n"
               "  p_Y: 25.520 MPa\n  T3: 108.991 kN m\n")
    problems, new = compare(shown, printed, 0.005)
    assert [p.split(" (")[0] for p in problems] == ["1669.095 shown, 1603.452 printed", "21.084 shown, 20.666 printed"]
    assert new == ["  F_Y: 1603.452 kN at t = 20.666 s (gravity 268.769)", "  ...", "  T3: 108.991 kN m"]
    assert compare("  T3: 108.990 kN m", printed, 0.005)[0] == []                    # within 0.5 %
    assert compare("  T3: 108.990 kN", printed, 0.5)[0][0].startswith("not printed")  # the words differ
    assert compare("states (9.9 s computing)", "states (0.2 s computing)", 0.005)[0] == []   # a time: not compared
    assert compare("transverse-72 at 5 mm", "transverse-73 at 5 mm", 0.5)[0]         # names are words
    assert compare("x = -0.000 kN", "x = 0.001 kN", 0.0)[0] == []                 # one unit of the last digit
    assert compare("x = 0.008 kN", "x = 0.000 kN", 0.005)[0]


def test_a_checked_block_is_found_after_its_command():
    text = ("## A\n\n```sh\nroadheader fk -o x.csv\n```\n\n<!-- checked: within 1 % -->\n```\nwrote 3 rows\n```\n\n"
            "```sh\nroadheader ik -o y.csv\n```\n\n```\nnot checked\n```\n")
    ((heading, items),) = section_blocks(GUIDES / "x.md", text)
    (cmds1, check), (cmds2, none) = items
    assert heading == "x: A" and cmds1 == ["roadheader fk -o x.csv"] and none is None
    assert check.path == GUIDES / "x.md"
    assert check.text == "wrote 3 rows\n" and check.rel == 0.01 and text[slice(*check.span)] == check.text


def test_a_command_a_session_ran_is_not_run_again_and_joins_the_sessions(tmp_path, monkeypatch):
    """The README's example of a guide's command runs once, in the guide's session, and prints for both."""
    calls = []
    monkeypatch.setattr(sys.modules[__name__], "run_command",
                        lambda line, cwd: calls.append(line) or subprocess.CompletedProcess(line, 0, "out\n", ""))
    check = Check("out\n", (0, 4), 0.0)
    items = [(["roadheader fk -o a"], None), (["roadheader  fk -o a", "roadheader ik -o b"], check)]
    [(got, printed)] = run_session("s", items, tmp_path)
    assert calls == ["roadheader fk -o a", "roadheader ik -o b"] and got is check and printed.count("out") == 2
    joined = dict(sessions())
    loads = next(c for name, c in joined.items() if name.startswith("README") and "What cutting costs" in name)
    assert sum(_key(line) == _key(loads[0]) for line in loads) >= 2          # README's and the guide's


def test_update_rewrites_the_checked_blocks_in_the_documents_they_are_in(tmp_path, monkeypatch):
    """Two documents, a session across them (the second reads what the first wrote): --update rewrites each
    one's marked block from what its commands print now, and nothing else."""
    block = "```sh\nroadheader {} -o {}\n```\n\n<!-- checked: within 1 % -->\n```\nF: {} kN\n```\n\nText 1.0 kN.\n"
    a, b = tmp_path / "a.md", tmp_path / "b.md"
    a.write_text("# A\n\n" + block.format("loads", "cycle", "1.0"))
    b.write_text("# B\n\n" + block.format("dynamics", "cycle/d.csv", "2.0"))
    printed = {"loads": "F: 1.5 kN\n", "dynamics": "F: 2.5 kN\n"}
    monkeypatch.setattr(sys.modules[__name__], "documents", lambda: [a, b])
    monkeypatch.setattr(sys.modules[__name__], "run_command", lambda line, cwd: subprocess.CompletedProcess(
        line, 0, printed[shlex.split(line)[1]], ""))
    assert [name for name, _ in session_blocks()] == ["a: A + b: B"]
    update([])
    assert a.read_text() == "# A\n\n" + block.format("loads", "cycle", "1.5")
    assert b.read_text() == "# B\n\n" + block.format("dynamics", "cycle/d.csv", "2.5")


def test_the_near_miss_sentence_is_what_fk_does(tmp_path):
    """The files guide's State CSV section: a near miss of an absent state is an error naming the state; beside
    the state itself it is carried through with a warning."""
    text = " ".join((GUIDES / "files.md").read_text(encoding="utf-8").split())
    assert ("A column whose name is a near miss of an absent state name (`l_y_dot` without `l_Y_dot`) is an error "
            "that names the state it resembles") in text
    assert "beside the state column itself it is carried through with a warning" in text

    def fk(header, row):
        states = tmp_path / "in.csv"
        states.write_text(f"{header}\n{row}\n")
        return subprocess.run([sys.executable, "-m", "roadheader", "fk", "-m", "paper-2016", "--states", str(states),
                               "--out", str(tmp_path / "o.csv")], capture_output=True, text=True, timeout=300)

    done = fk("H,l_Y,l_S,l_y_dot", "0,2100,1538,+5")
    assert done.returncode == 2 and not (tmp_path / "o.csv").exists()
    assert done.stderr.startswith("error: ") and "'l_y_dot' looks like a misspelling of 'l_Y_dot'" in done.stderr
    done = fk("H,l_Y,l_S,l_Y_dot,l_y_dot", "0,2100,1538,5,+5")
    assert done.returncode == 0 and "warning:" in done.stderr and "'l_y_dot'" in done.stderr
    with open(tmp_path / "o.csv", newline="") as f:
        header, first = list(csv.reader(f))[:2]
    assert first[header.index("l_y_dot")] == "+5"      # carried through verbatim


def update(headings: list[str]) -> None:
    """Regenerate the checked output blocks (of the sessions whose name holds one of ``headings``, or of all)
    from what their commands print now, and write the documents they are in."""
    edits = []
    for name, items in session_blocks():
        if not any(check for _, check in items) or (headings and not any(h in name for h in headings)):
            continue
        print(f"running {name} ...", file=sys.stderr)
        with tempfile.TemporaryDirectory() as tmp:
            for check, printed in run_session(name, items, Path(tmp)):
                problems, new = compare(check.text, printed, check.rel)
                edits.append((check.path, check.span, "\n".join(new) + "\n"))
                for p in problems:
                    print(f"  {p}", file=sys.stderr)
    for path in sorted({path for path, _, _ in edits}):
        text = path.read_text(encoding="utf-8")
        mine = sorted(((span, new) for p, span, new in edits if p == path), reverse=True)
        for (a, b), new in mine:
            text = text[:a] + new + text[b:]
        path.write_text(text, encoding="utf-8")
        print(f"regenerated {len(mine)} block(s) of {path}", file=sys.stderr)


if __name__ == "__main__":
    if sys.argv[1:2] != ["--update"]:
        sys.exit("usage: python3 tests/test_readme.py --update [HEADING ...]")
    update(sys.argv[2:])
